"""Landing time at sea over the calm-water landing of the same draw, per algorithm, compared
value and sea state (issue target: p95 ≤ 2).

    python scripts/landing_time_ratio.py runs/sea-states-deck runs/sea-states-calm

SEA is a campaign with a ``world.sea`` grid (and a compared key, e.g. ``landing.deck``); CALM
flies the same draws (same seed and vary) in calm water (configs/campaigns/sea-states-calm.yaml).
A run that did not land at sea has no landing time: its ratio counts as infinite (so p95 is
infinite when more than 5 % did not land); a pair whose calm run did not land is left out and
counted.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from dmpc_codegen.campaign.runner import open_campaign
from dmpc_codegen.campaign.store import read_records


def _sea_state(record) -> str:
    sea = record.drawn.get("world.sea")
    sea = json.loads(sea) if isinstance(sea, str) else sea
    return f"H_s {sea['significant_wave_height_m']:g} m" if sea else "?"


def _percentile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q, method="higher")) if values else float("nan")


def ratios(sea_dir: Path, calm_dir: Path) -> list[str]:
    sea = read_records(sea_dir, open_campaign(sea_dir).spec)
    calm = {(r.algorithm, r.draw): r.metrics.get("landing_time_s")
            for r in read_records(calm_dir, open_campaign(calm_dir).spec)
            if r.error is None and r.metrics.get("landed")}
    cells: dict[tuple, list[float]] = {}
    no_calm: dict[tuple, int] = {}
    for r in sea:
        if r.error is not None:
            continue
        key = (r.algorithm, "/".join(str(v) for v in r.compared.values()), _sea_state(r))
        reference = calm.get((r.algorithm, r.draw))
        if reference is None:
            no_calm[key] = no_calm.get(key, 0) + 1
            continue
        time = r.metrics.get("landing_time_s") if r.metrics.get("landed") else None
        cells.setdefault(key, []).append(np.inf if time is None else time / reference)
    lines = ["| algorithm | compared | sea state | pairs | ratio p50 | ratio p95 | max | ≤ 2× | "
             "calm run not landed |", "|---|---|---|---:|---:|---:|---:|---|---:|"]
    for key in sorted(cells):
        values = cells[key]
        within = sum(v <= 2.0 for v in values)
        lines.append(f"| {key[0]} | {key[1] or '–'} | {key[2]} | {len(values)} | "
                     f"{_percentile(values, 50):.2f} | {_percentile(values, 95):.2f} | "
                     f"{max(values):.2f} | {within}/{len(values)} | {no_calm.get(key, 0)} |")
    return lines


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    print(f"sea = {sys.argv[1]}, calm = {sys.argv[2]}\n")
    print("\n".join(ratios(Path(sys.argv[1]), Path(sys.argv[2]))))
