"""Pair two campaigns flown on the same draws (same spec seed and vary, other base config) and
print, per algorithm, landed and violation rates (Wilson 95 %) and McNemar's exact test.

    python scripts/compare_campaigns.py runs/A runs/B

Used to check an opt-in solver setting in closed loop (README: Benchmarks, the vertical QP).
"""

from __future__ import annotations

import sys
from pathlib import Path

from dmpc_codegen.campaign.report import OUTCOMES, outcome
from dmpc_codegen.campaign.runner import finished_records
from dmpc_codegen.campaign.stats import mcnemar_exact, wilson


def paired(a_dir: Path, b_dir: Path) -> list[str]:
    a_runs, b_runs = finished_records(a_dir), finished_records(b_dir)
    lines = ["| algorithm | outcome | runs | A | B | only A | only B | p-value |",
             "|---|---|---:|---|---|---:|---:|---:|"]
    for algorithm in sorted({r.algorithm for r in a_runs}):
        b_by_draw = {r.draw: r for r in b_runs if r.algorithm == algorithm}
        pairs = [(r, b_by_draw[r.draw]) for r in a_runs if r.algorithm == algorithm
                 and r.draw in b_by_draw]
        for name, label in OUTCOMES.items():
            a = [outcome(x.metrics, name) for x, _ in pairs]
            b = [outcome(y.metrics, name) for _, y in pairs]
            test = mcnemar_exact(a, b)
            lines.append(f"| {algorithm} | {label} | {len(pairs)} | {wilson(sum(a), len(a))} | "
                         f"{wilson(sum(b), len(b))} | {test.only_a} | {test.only_b} | "
                         f"{test.p_value:.3g} |")
    return lines


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    print(f"A = {sys.argv[1]}, B = {sys.argv[2]}\n")
    print("\n".join(paired(Path(sys.argv[1]), Path(sys.argv[2]))))
