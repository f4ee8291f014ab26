"""Per sea state, algorithm and compared value: landed and violation rates (Wilson 95 %),
McNemar between the compared values on the same draws, touchdown quality (closing speed
p50 / p95, pad tilt p95, soft / firm / hard tiers), go-arounds, and — given CALM — the landing
time over the calm-water landing of the same draw (issue target: p95 ≤ 2).

    python scripts/deck_campaign_table.py runs/sea-states-deck [runs/sea-states-calm]
    python scripts/deck_campaign_table.py runs/sea-states-at-sea runs/sea-states-calm \
        --paired runs/sea-states-deck[:fixed]

The landing-time ratio's p95 is also given over the landed runs alone (in brackets).
SEA: a campaign with a ``world.sea`` grid and a compared key (configs/campaigns/
sea-states-deck.yaml); CALM: its draws in calm water (sea-states-calm.yaml). A run that did not
land at sea counts as an infinite ratio (p95 is infinite when more than 5 % did not land); a
draw whose calm run did not land (or was not flown) is left out of the ratio and counted.

--paired OTHER[:VALUE]: SEA has no compared key (configs/campaigns/sea-states-at-sea.yaml) and
flies the draws of OTHER (the same seed, vary and grid: draw i is the same wind, sea and
geometry); the rows compare OTHER's runs with its compared value VALUE (default ``fixed``)
against SEA's, on the draws SEA flew (a campaign cut short), McNemar on the same draws.
Refused when a shared draw index has other drawn values in the two folders. An OTHER with no
compared key (another arm of the same draws, e.g. a key set in its base scenario) is paired
whole, its rows labelled by its folder's name: give it without ``:VALUE``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from dmpc_codegen.campaign.report import outcome, rate, touchdown_quality
from dmpc_codegen.campaign.runner import finished_records, open_campaign
from dmpc_codegen.campaign.stats import mcnemar_exact


def _hs(record) -> float:
    sea = record.drawn.get("world.sea")
    return (json.loads(sea) if isinstance(sea, str) else sea)["significant_wave_height_m"]


def _ratio(runs, calm: dict) -> str:
    """p50 / p95 of landing time over the same draw's calm landing, and how many lacked one."""
    ratios = [np.inf if not r.metrics.get("landed") else r.metrics["landing_time_s"] / calm[r.draw]
              for r in runs if r.draw in calm]
    if not ratios:
        return "– | –"
    p50, p95 = (float(np.percentile(ratios, q, method="higher")) for q in (50, 95))
    landed = [v for v in ratios if np.isfinite(v)]
    p95_landed = float(np.percentile(landed, 95, method="higher")) if landed else float("nan")
    return f"{p50:.2f} / {p95:.2f} ({p95_landed:.2f}) | {len(runs) - len(ratios)}"


def _labelled(sea_dir: Path, paired: tuple[Path, str] | None):
    """(records, compared key, the label of each record): SEA's own compared values, or with
    ``paired`` OTHER's runs with VALUE against SEA's (labelled by SEA's folder name)."""
    runs = finished_records(sea_dir)
    if paired is None:
        key = open_campaign(sea_dir).spec.compared_key
        return runs, key, {id(r): r.compared.get(key) for r in runs}
    other_dir, value = paired
    key = open_campaign(other_dir).spec.compared_key
    if key is None and value is not None:
        sys.exit(f"--paired: {other_dir} compares no key; give it without :{value}")
    value = value or "fixed" if key is not None else None
    flown = {(r.algorithm, r.draw) for r in runs}  # a SEA cut short pairs with its own draws
    other = [r for r in finished_records(other_dir)
             if (key is None or r.compared.get(key) == value) and (r.algorithm, r.draw) in flown]
    if not other:  # a misspelt VALUE (or no shared draw) would leave SEA's arm alone
        values = sorted({str(r.compared.get(key)) for r in finished_records(other_dir)})
        sys.exit(f"--paired: no run of {other_dir} with {key} = {value!r} on the draws of "
                 f"{sea_dir} (its values: {', '.join(values)})")
    drawn = {r.draw: r.drawn for r in other}
    for r in runs:
        if r.draw in drawn and drawn[r.draw] != r.drawn:
            sys.exit(f"--paired: draw {r.draw} differs between {sea_dir} and {other_dir}")
    if key is None:  # two arms of the same draws, by their folders' names
        value = other_dir.name if other_dir.name != sea_dir.name else str(other_dir)
    labels = {id(r): value for r in other} | {id(r): sea_dir.name for r in runs}
    return other + runs, key or "campaign", labels


def table(sea_dir: Path, calm_dir: Path | None, paired: tuple[Path, str] | None = None
          ) -> list[str]:
    runs, key, label = _labelled(sea_dir, paired)
    calm = {} if calm_dir is None else {
        (r.algorithm, r.draw): r.metrics["landing_time_s"] for r in finished_records(calm_dir)
        if r.metrics.get("landed")}
    lines = ["| H_s (m) | algorithm | `" + str(key) + "` | runs | landed | any violation | "
             "closing p50 / p95 (m/s) | tilt p95 (°) | soft / firm / hard / none | go-arounds | "
             "time / calm p50 / p95 (p95 of the landed) | no calm landing | McNemar landed (only A / only B, p) |",
             "|---|---|---|---:|---|---|---|---:|---|---:|---|---:|---|"]
    for hs in sorted({_hs(r) for r in runs}):
        for algorithm in dict.fromkeys(r.algorithm for r in runs):
            cell = [r for r in runs if _hs(r) == hs and r.algorithm == algorithm]
            values = list(dict.fromkeys(label[id(r)] for r in cell))
            by_value = {v: {r.draw: r for r in cell if label[id(r)] == v} for v in values}
            paired = sorted(set.intersection(*(set(d) for d in by_value.values())))
            test = (mcnemar_exact(*([outcome(by_value[v][d].metrics, "landed") for d in paired]
                                    for v in values)) if len(values) == 2 else None)
            for value in values:
                mine = list(by_value[value].values())
                rows = [r.metrics for r in mine]
                q = touchdown_quality(rows)
                closing = " / ".join("–" if q[f"touchdown_relative_speed_mps p{p}"] is None
                                     else f"{q[f'touchdown_relative_speed_mps p{p}']:.2f}"
                                     for p in (50, 95))
                tilt = q["touchdown_pad_tilt_deg p95"]
                mcnemar = ("" if test is None or value != values[-1] else
                           f"{test.only_a} / {test.only_b}, p = {test.p_value:.3g}")
                go_arounds = sum(r.get("go_arounds") or 0 for r in rows)
                lines.append(
                    f"| {hs:g} | {algorithm} | {value} | {len(rows)} | {rate(rows, 'landed')} | "
                    f"{rate(rows, 'unsafe')} | {closing} | "
                    f"{'–' if tilt is None else f'{tilt:.1f}'} | {q['soft']} / {q['firm']} / "
                    f"{q['hard']} / {q['no touchdown']} | {go_arounds} | "
                    f"{_ratio(mine, {d: t for (a, d), t in calm.items() if a == algorithm})} | "
                    f"{mcnemar} |")
    return lines


def _paired_arg(args: list[str]) -> tuple[list[str], tuple[Path, str] | None]:
    if "--paired" not in args:
        return args, None
    i = args.index("--paired")
    if i + 1 >= len(args):
        sys.exit("--paired: needs a campaign folder (OTHER[:VALUE])")
    folder, _, value = args[i + 1].partition(":")
    return args[:i] + args[i + 2:], (Path(folder), value or None)


if __name__ == "__main__":
    positional, paired = _paired_arg(sys.argv[1:])
    if len(positional) not in (1, 2):
        sys.exit(__doc__)
    print("\n".join(table(Path(positional[0]), Path(positional[1]) if len(positional) == 2
                          else None, paired)))
