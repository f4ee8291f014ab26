"""Pair two campaigns flown on the same draws (same spec seed and vary, other base config) and
print, per algorithm, landed and violation rates (Wilson 95 %) and McNemar's exact test.

    python scripts/compare_campaigns.py runs/A runs/B

Used to check an opt-in solver setting in closed loop (README: Benchmarks, the vertical QP).
Then the touchdowns of the same pairs, per algorithm and over both (README: the levers of the
at-sea landing): landed, closing speed p50 / p95 / max, pad tilt p95 / max over the runs that
touched down, landing time p50 / p95 with a run that did not land counted as 99 s, go-arounds.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from dmpc_codegen.campaign.report import OUTCOMES, outcome
from dmpc_codegen.campaign.runner import finished_records
from dmpc_codegen.campaign.stats import mcnemar_exact, wilson


def paired(a_dir: Path, b_dir: Path) -> list[str]:
    all_pairs = _pairs(a_dir, b_dir)
    lines = ["| algorithm | outcome | runs | A | B | only A | only B | p-value |",
             "|---|---|---:|---|---|---:|---:|---:|"]
    for algorithm in sorted({r.algorithm for r in finished_records(a_dir)}):
        pairs = [(a, b) for a, b in all_pairs if a.algorithm == algorithm]
        for name, label in OUTCOMES.items():
            a = [outcome(x.metrics, name) for x, _ in pairs]
            b = [outcome(y.metrics, name) for _, y in pairs]
            test = mcnemar_exact(a, b)
            lines.append(f"| {algorithm} | {label} | {len(pairs)} | {wilson(sum(a), len(a))} | "
                         f"{wilson(sum(b), len(b))} | {test.only_a} | {test.only_b} | "
                         f"{test.p_value:.3g} |")
    return lines


NOT_LANDED_S = 99.0
"""The landing time a run that did not land counts as in the time percentiles."""


def _pairs(a_dir: Path, b_dir: Path) -> list[tuple]:
    a_runs, b_runs = finished_records(a_dir), finished_records(b_dir)
    b_by_id = {(r.algorithm, r.draw): r for r in b_runs}
    return [(r, b_by_id[(r.algorithm, r.draw)]) for r in a_runs if (r.algorithm, r.draw) in b_by_id]


def _touchdowns(rows: list[dict]) -> str:
    def values(metric):
        return [r[metric] for r in rows if r.get("touched_down") and r.get(metric) is not None]

    def spread(v, percentiles, digits):
        if not v:
            return "–"
        return " / ".join(f"{x:.{digits}f}" for x in (*np.percentile(v, percentiles,
                                                                       method="higher"), max(v)))
    time = [r["landing_time_s"] if r.get("landed") else NOT_LANDED_S for r in rows]
    return (f"{sum(bool(r.get('landed')) for r in rows)}/{len(rows)} | "
            f"{spread(values('touchdown_relative_speed_mps'), [50, 95], 2)} | "
            f"{spread(values('touchdown_pad_tilt_deg'), [95], 1)} | "
            + " / ".join(f"{v:.1f}" for v in np.percentile(time, [50, 95], method="higher"))
            + f" | {sum(r.get('go_arounds') or 0 for r in rows):g} |")


def touchdowns(a_dir: Path, b_dir: Path) -> list[str]:
    pairs = _pairs(a_dir, b_dir)
    lines = ["| algorithm | arm | pairs | landed | closing p50 / p95 / max (m/s) | "
             "tilt p95 / max (°) | time p50 / p95 (s) | go-arounds |",
             "|---|---|---:|---|---|---|---|---:|"]
    for algorithm in [*sorted({a.algorithm for a, _ in pairs}), "both"]:
        mine = [p for p in pairs if algorithm in ("both", p[0].algorithm)]
        for arm, side in (("A", 0), ("B", 1)):
            lines.append(f"| {algorithm} | {arm} | {len(mine)} | "
                         + _touchdowns([p[side].metrics for p in mine]))
    return lines


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    print(f"A = {sys.argv[1]}, B = {sys.argv[2]}\n")
    print("\n".join(paired(Path(sys.argv[1]), Path(sys.argv[2]))))
    print()
    print("\n".join(touchdowns(Path(sys.argv[1]), Path(sys.argv[2]))))
