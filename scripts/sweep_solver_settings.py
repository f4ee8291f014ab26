"""A grid of per-problem solver settings through ``bench replay``, side by side in one run.

    python scripts/sweep_solver_settings.py --problem vertical --algorithm distributed \\
        --base relax_initial_rows=true --grid max_iter=20,40 --grid fallback=piqp \\
        -- --seeds 3

Every combination of the ``--grid KEY=V1,V2,...`` values (a cartesian product), each with
the ``--base`` entries, becomes one ``--variant`` of ``dmpc-codegen bench replay`` after the
reference variant (``--reference``, default the config as given); arguments after ``--`` go
to ``bench replay`` unchanged. The replay prints iterations, time (× the reference) and the
first input's error against a precise solve per scenario, which is what a setting is chosen
by; the closed loop of the winner is then checked with ``bench landings`` / a campaign pair
(scripts/compare_campaigns.py).
"""

from __future__ import annotations

import argparse
import itertools
import subprocess
import sys


def variants(base: list[str], grid: list[str], reference: str) -> list[str]:
    """The replay's ``--variant`` values: the reference, then one per grid combination."""
    axes = []
    for item in grid:
        key, sep, values = item.partition("=")
        if not sep or not key or not values:
            raise SystemExit(f"--grid {item!r}: expected KEY=V1,V2,...")
        axes.append([f"{key}={value}" for value in values.split(",")])
    out = [reference]
    for combination in itertools.product(*axes):
        entries = list(base) + list(combination)
        out.append(" ".join(combination) + ":" + ",".join(entries))
    return out


def main(argv: list[str]) -> int:
    split = argv.index("--") if "--" in argv else len(argv)
    own, rest = argv[:split], argv[split + 1:]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="vertical")
    parser.add_argument("--algorithm", default=None)
    parser.add_argument("--base", action="append", default=[], metavar="KEY=VALUE",
                        help="An entry every grid variant has (repeatable).")
    parser.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...",
                        help="One axis of the grid (repeatable).")
    parser.add_argument("--reference", default="default:", metavar="LABEL:ENTRIES",
                        help="The first variant, which the ratios refer to.")
    parser.add_argument("--dry-run", action="store_true", help="Print the command only.")
    args = parser.parse_args(own)
    command = [sys.executable, "-m", "dmpc_codegen.cli", "bench", "replay", "--problem", args.problem]
    if args.algorithm:
        command += ["--algorithm", args.algorithm]
    for variant in variants(args.base, args.grid, args.reference):
        command += ["--variant", variant]
    command += rest
    if args.dry_run:
        print(" ".join(f"'{c}'" if " " in c or ":" in c else c for c in command))
        return 0
    return subprocess.call(command)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
