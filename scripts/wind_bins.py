"""A wind campaign's outcomes by mean wind speed and turbulence, per algorithm and compared
value: runs, landed and any safety violation (Wilson 95 %), touchdown distance p50 / p95.

    python scripts/wind_bins.py runs/wind [--edges 0,4,8,10,12]

The campaign report bins each factor alone; the issue's targets are joint ones (mean wind
≤ 10 m/s with moderate turbulence; calm water at ≤ 10 m/s), so this prints those cells too.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from dmpc_codegen.campaign.runner import open_campaign
from dmpc_codegen.campaign.stats import wilson
from dmpc_codegen.campaign.store import read_records

SPEED = "world.wind.mean_mps.speed"
TURBULENCE = "world.wind.turbulence"


def _arm(record) -> str:
    return "/".join([record.algorithm, *map(str, record.compared.values())][:2])


def _row(label: str, records) -> str:
    n = len(records)
    landed = wilson(sum(r.landed for r in records), n)
    unsafe = wilson(sum(r.unsafe for r in records), n)
    distances = [r.metrics["touchdown_distance_m"] for r in records
                 if r.metrics.get("touchdown_distance_m") is not None]
    td = ("–" if not distances else
          " / ".join(f"{v:.2f}" for v in np.percentile(distances, [50, 95])))
    return f"| {label} | {n} | {landed} | {unsafe} | {td} |"


def _calm_water(record) -> bool:
    sea = record.drawn.get("world.sea")
    sea = json.loads(sea) if isinstance(sea, str) else sea
    return sea is not None and sea["significant_wave_height_m"] == 0.0


def tables(folder: Path, edges: list[float]) -> list[str]:
    campaign = open_campaign(folder)
    records = [r for r in read_records(folder, campaign.spec) if r.error is None]
    lines = []
    for arm in sorted({_arm(r) for r in records}):
        mine = [r for r in records if _arm(r) == arm]
        lines += [f"### {arm}", "", "| mean wind (m/s), turbulence | runs | landed | "
                  "any safety violation | touchdown distance p50 / p95 (m) |",
                  "|---|---:|---|---|---|"]
        for turbulence in ("none", "light", "moderate"):
            for lo, hi in zip(edges, edges[1:]):
                cell = [r for r in mine if r.drawn[TURBULENCE] == turbulence
                        and lo <= r.drawn[SPEED] < hi]
                if cell:
                    lines.append(_row(f"[{lo:g}, {hi:g}), {turbulence}", cell))
        within = [r for r in mine if r.drawn[SPEED] <= 10.0]
        lines.append(_row("≤ 10, any turbulence", within))
        lines.append(_row("≤ 10, calm water (sea state 0)", [r for r in within if _calm_water(r)]))
        lines.append(_row("[9, 11), moderate", [r for r in mine if r.drawn[TURBULENCE] ==
                                                "moderate" and 9.0 <= r.drawn[SPEED] < 11.0]))
        lines.append("")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--edges", default="0,4,8,10,12.01")
    args = parser.parse_args()
    print("\n".join(tables(args.folder, [float(e) for e in args.edges.split(",")])))


if __name__ == "__main__":
    main()
