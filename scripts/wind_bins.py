"""A wind campaign's outcomes by mean wind speed and turbulence, per algorithm and compared
value: runs, landed and any safety violation (Wilson 95 %), touchdown distance p50 / p95 and
the share of touchdowns within 0.3 m of the pad centre (Wilson 95 %).

    python scripts/wind_bins.py runs/wind [--edges 0,4,8,10,12]
    python scripts/wind_bins.py runs/wind-10 runs/wind-10-centred   # two campaigns, paired

Given several campaign folders of the same draws (the same seed and vary, another base), each
arm is named after its folder too and the paired table compares across them, draw by draw.

The campaign report bins each factor alone; the issue's targets are joint ones (mean wind
≤ 10 m/s with moderate turbulence; calm water at ≤ 10 m/s), so this prints those cells too.
"p95 ≤ 0.3 m" is "at least 95 % of the touchdowns within 0.3 m": the last column gives that
share with its interval, and the paired table McNemar's test on it (draws where both arms
touched down), on landed and on any safety violation, between every two arms.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from dmpc_codegen.campaign.runner import finished_records
from dmpc_codegen.campaign.stats import mcnemar_exact, wilson

SPEED = "world.wind.mean_mps.speed"
WITHIN_M = 0.3
"""The issue's touchdown accuracy: p95 of the touchdown distance ≤ 0.3 m."""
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
    within = wilson(sum(d <= WITHIN_M for d in distances), len(distances))
    return f"| {label} | {n} | {landed} | {unsafe} | {td} | {within} |"


def _touchdown(record) -> float | None:
    return record.metrics.get("touchdown_distance_m")


def paired(records) -> list[str]:
    """McNemar between every two arms on the draws both flew: landed, unsafe, within 0.3 m."""
    arms = sorted({_arm(r) for r in records})
    by = {(_arm(r), r.draw): r for r in records}
    lines = ["| A vs B | draws | landed only A / only B (p) | unsafe only A / only B (p) | "
             f"within {WITHIN_M:g} m only A / only B (p) |", "|---|---:|---|---|---|"]
    for i, a in enumerate(arms):
        for b in arms[i + 1:]:
            draws = sorted({d for (arm, d) in by if arm == a} & {d for (arm, d) in by if arm == b})
            pairs = [(by[a, d], by[b, d]) for d in draws]
            cells = []
            for outcome in (lambda r: bool(r.landed), lambda r: bool(r.unsafe)):
                t = mcnemar_exact([outcome(x) for x, _ in pairs], [outcome(y) for _, y in pairs])
                cells.append(f"{t.only_a} / {t.only_b} ({t.p_value:.2g})")
            both = [(x, y) for x, y in pairs if _touchdown(x) is not None
                    and _touchdown(y) is not None]
            t = mcnemar_exact([_touchdown(x) <= WITHIN_M for x, _ in both],
                              [_touchdown(y) <= WITHIN_M for _, y in both])
            cells.append(f"{t.only_a} / {t.only_b} ({t.p_value:.2g}, {len(both)} pairs)")
            lines.append(f"| {a} vs {b} | {len(pairs)} | " + " | ".join(cells) + " |")
    return lines


def _calm_water(record) -> bool:
    sea = record.drawn.get("world.sea")
    sea = json.loads(sea) if isinstance(sea, str) else sea
    return sea is not None and sea["significant_wave_height_m"] == 0.0


def _records(folder: Path, label: bool) -> list:
    records = finished_records(folder)
    if not label:
        return records
    return [dataclasses.replace(r, algorithm=f"{r.algorithm} @ {folder.name}") for r in records]


def same_draws(folders: dict[str, list]) -> None:
    """Refuse folders whose shared draw indices hold other values of the keys both drew (not
    the same seed and vary): pairing them draw by draw would compare unrelated landings."""
    first, *others = folders.items()
    seen = {r.draw: r.drawn for r in first[1]}
    for name, records in others:
        for r in records:
            drawn = seen.get(r.draw)
            if drawn is not None and any(drawn[k] != r.drawn[k] for k in drawn.keys() & r.drawn):
                raise SystemExit(f"draw {r.draw} differs between {first[0]} and {name}: "
                                 "several folders must be of the same draws (seed and vary)")


def tables(folders: list[Path], edges: list[float]) -> list[str]:
    by_folder = {str(folder): _records(folder, len(folders) > 1) for folder in folders}
    same_draws(by_folder)
    records = [r for mine in by_folder.values() for r in mine]
    lines = []
    for arm in sorted({_arm(r) for r in records}):
        mine = [r for r in records if _arm(r) == arm]
        lines += [f"### {arm}", "", "| mean wind (m/s), turbulence | runs | landed | "
                  "any safety violation | touchdown distance p50 / p95 (m) | "
                  f"touchdowns within {WITHIN_M:g} m |", "|---|---:|---|---|---|---|"]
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
    return lines + ["### paired, all draws", ""] + paired(records) + [""]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, nargs="+")
    parser.add_argument("--edges", default="0,4,8,10,12.01")
    args = parser.parse_args()
    print("\n".join(tables(args.folder, [float(e) for e in args.edges.split(",")])))


if __name__ == "__main__":
    main()
