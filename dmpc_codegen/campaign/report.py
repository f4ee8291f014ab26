"""``campaign report``: report.md and plots from a campaign's results table.

Per algorithm (and compared value: an *arm*) the landed rate and the rate of runs with any
safety violation (Wilson 95 %), McNemar's exact test between algorithms on the same draws, the
touchdown quality (distance, closing speed and pad tilt percentiles, soft / firm / hard
tiers) — with a compared key, per algorithm for each value, with McNemar between the values on
the same draws — the rates binned by each varied factor, the distributions of touchdown speed,
distance and minimum margin, and the worst runs with the command that replays each.
"""

from __future__ import annotations

import itertools
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .draws import compared_cell
from .runner import Campaign
from .stats import Rate, mcnemar_exact, wilson
from .spec import CampaignSpec, Choice, Grid
from .store import compared_stored, continuous_columns, drawn_schema, read_table

REPORT, PLOTS = "report.md", "plots"
OUTCOMES = {"landed": "landed", "unsafe": "any safety violation"}
DISTRIBUTIONS = ("touchdown_vertical_speed_mps", "touchdown_relative_speed_mps",
                 "touchdown_distance_m", "touchdown_pad_tilt_deg", "min_safety_margin_m")
WORST = 10
TIERS = (("soft", 0.3), ("firm", 0.5), ("hard", float("inf")))
"""Touchdown quality by closing speed (m/s): soft ≤ 0.3, firm ≤ 0.5, hard above."""


@dataclass(frozen=True)
class Arm:
    """The runs of one algorithm with one compared value (the value None: no compared key)."""

    algorithm: str
    value: Any = None
    """The compared value as its column holds it."""
    compared: bool = False
    """Whether the spec compares a key (a compared value may be None: ``null``)."""

    @property
    def value_label(self) -> str:
        return "null" if self.value is None else str(self.value)

    @property
    def label(self) -> str:
        """``cascade``, or ``cascade/on`` with a compared value."""
        return f"{self.algorithm}/{self.value_label}" if self.compared else self.algorithm


def arms_of(spec: CampaignSpec, rows: list[dict]) -> list[Arm]:
    """Every (algorithm, compared value) with a recorded run, in the spec's order."""
    values = [compared_stored(spec, v) for v in spec.compared_values] if spec.compare else [None]
    key = spec.compared_key
    return [Arm(a, v, key is not None) for a in spec.algorithms for v in values
            if any(r["algorithm"] == a and (key is None or r.get(key) == v) for r in rows)]


def outcome(row: dict, name: str) -> bool:
    """``landed``: the run landed; ``unsafe``: it had a safety-violation step."""
    if name == "landed":
        return bool(row.get("landed"))
    return (row.get("safety_violation_steps") or 0) > 0


def flown(rows: list[dict], arm: Arm, key: str | None = None) -> list[dict]:
    """The runs of ``arm`` (``key``: the compared key) that completed (a run that raised has
    no outcome)."""
    return [r for r in rows if r["algorithm"] == arm.algorithm and r["error"] is None
            and (key is None or r.get(key) == arm.value)]


def rate(rows: list[dict], name: str) -> Rate:
    return wilson(sum(outcome(r, name) for r in rows), len(rows))


def write_report(campaign: Campaign, note: Callable[[str], None] = lambda line: None) -> Path:
    """Write ``report.md`` and ``plots/*.png`` into the campaign folder; returns the report.
    ``note``: told when the results table had to be rebuilt from the run records."""
    rows = read_table(campaign.out_dir, campaign.spec, note).to_pylist()
    arms, key = arms_of(campaign.spec, rows), campaign.spec.compared_key
    runs = {arm: flown(rows, arm, key) for arm in arms}
    plots = campaign.out_dir / PLOTS
    plots.mkdir(exist_ok=True)
    sections = [_header(campaign, rows), _rates_table(rows, runs, key),
                _paired_table(runs, [(a, b) for a, b in itertools.combinations(arms, 2)
                                     if a.value == b.value],
                              "## Paired comparison (McNemar's exact test on the same draws)"),
                _quality_section(runs, key), _factor_section(campaign, rows, runs, plots),
                _distributions(runs, plots), _worst(campaign, rows), _errors(rows)]
    path = campaign.out_dir / REPORT
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text("\n\n".join(s for s in sections if s) + "\n")
    os.replace(tmp, path)
    return path


def _header(campaign: Campaign, rows: list[dict]) -> str:
    spec = campaign.spec
    varied = ", ".join(f"`{k}`" for k in spec.vary) or "nothing"
    compared = (f"; compared on the same draws: `{spec.compared_key}` = "
                + " / ".join(f"`{compared_cell(v)}`" for v in spec.compared_values)
                + " (runs of algorithm A with value v: `A/v`)" if spec.compare else "")
    return (f"# Campaign report: {campaign.out_dir.name}\n\n{len(rows)} runs recorded of "
            f"the spec's {len(campaign.tasks)}; base `{spec.base}`, seed {spec.seed}, "
            f"{spec.runs} draws per algorithm{' per grid cell' if spec.grid_keys else ''}; "
            f"varied: {varied}{compared}. Intervals are Wilson 95 %.")


def _rates_table(rows: list[dict], runs: dict[Arm, list[dict]], key: str | None) -> str:
    lines = ["## Outcomes per algorithm" + (f" and `{key}`" if key else ""), "",
             "| algorithm | runs | landed | any safety violation | errors |", "|---|---:|---|---|---:|"]
    for arm, done in runs.items():
        errors = sum(r["algorithm"] == arm.algorithm and r["error"] is not None
                     and (key is None or r.get(key) == arm.value) for r in rows)
        lines.append(f"| {arm.label} | {len(done)} | {rate(done, 'landed')} | "
                     f"{rate(done, 'unsafe')} | {errors} |")
    return "\n".join(lines)


def paired_test(a: list[dict], b: list[dict], name: str):
    """McNemar's exact test of outcome ``name`` between two arms' runs of the same draws."""
    by_draw = {r["draw"]: r for r in b}
    pairs = [(r, by_draw[r["draw"]]) for r in a if r["draw"] in by_draw]
    return mcnemar_exact([outcome(x, name) for x, _ in pairs], [outcome(y, name) for _, y in pairs])


def _paired_table(runs: dict[Arm, list[dict]], pairs: list[tuple[Arm, Arm]], title: str) -> str:
    if not pairs:
        return ""
    lines = [title, "", "| outcome | A | B | only A | only B | both | p-value |",
             "|---|---|---|---:|---:|---:|---:|"]
    for name, label in OUTCOMES.items():
        for a, b in pairs:
            test = paired_test(runs[a], runs[b], name)
            lines.append(f"| {label} | {a.label} | {b.label} | {test.only_a} | {test.only_b} | "
                         f"{test.both} | {test.p_value:.3g} |")
    return "\n".join(lines)


def touchdown_quality(rows: list[dict]) -> dict[str, Any]:
    """Of the runs that touched down: touchdown distance and closing speed p50 / p95, pad tilt
    p95 (None without a touchdown), the tier counts and the runs without a touchdown."""
    touched = [r for r in rows if _finite(r.get("touchdown_relative_speed_mps"))]
    quality: dict[str, Any] = {"no touchdown": len(rows) - len(touched)}
    for metric, percentiles in (("touchdown_distance_m", (50, 95)),
                                ("touchdown_relative_speed_mps", (50, 95)),
                                ("touchdown_pad_tilt_deg", (95,))):
        values = [r[metric] for r in touched if _finite(r.get(metric))]
        for q in percentiles:
            quality[f"{metric} p{q}"] = float(np.percentile(values, q)) if values else None
    speeds = [r["touchdown_relative_speed_mps"] for r in touched]
    low = -float("inf")
    for tier, high in TIERS:
        quality[tier] = sum(low < v <= high for v in speeds)
        low = high
    return quality


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and bool(np.isfinite(value))


QUALITY_HEADER = ("| runs | landed | any safety violation | touchdown distance p50 / p95 (m) | "
                  "closing speed p50 / p95 (m/s) | pad tilt p95 (deg) | soft ≤ 0.3 | "
                  "firm ≤ 0.5 | hard > 0.5 | no touchdown |")


def _quality_line(label: str, rows: list[dict]) -> str:
    q = touchdown_quality(rows)

    def pair(metric: str) -> str:
        return " / ".join("–" if q[f"{metric} p{p}"] is None else f"{q[f'{metric} p{p}']:.3f}"
                          for p in (50, 95))
    tilt = q["touchdown_pad_tilt_deg p95"]
    return (f"| {label} | {len(rows)} | {rate(rows, 'landed')} | {rate(rows, 'unsafe')} | "
            f"{pair('touchdown_distance_m')} | {pair('touchdown_relative_speed_mps')} | "
            f"{'–' if tilt is None else f'{tilt:.2f}'} | {q['soft']} | {q['firm']} | "
            f"{q['hard']} | {q['no touchdown']} |")


def _quality_section(runs: dict[Arm, list[dict]], key: str | None) -> str:
    """Touchdown quality per algorithm; with a compared key, per algorithm a table of its
    values and McNemar between them on the same draws."""
    rule = "|---|---:|---|---|---|---|---:|---:|---:|---:|---:|"
    if key is None:
        return "\n".join(["## Touchdown quality (closing speed tiers, m/s)", "",
                          "| algorithm " + QUALITY_HEADER, rule]
                         + [_quality_line(arm.label, done) for arm, done in runs.items()])
    lines = [f"## Compared on the same draws: `{key}`", ""]
    for algorithm in dict.fromkeys(arm.algorithm for arm in runs):
        mine = {arm: done for arm, done in runs.items() if arm.algorithm == algorithm}
        lines += [f"### {algorithm}", "", f"| `{key}` " + QUALITY_HEADER, rule]
        lines += [_quality_line(arm.value_label, done) for arm, done in mine.items()]
        lines += ["", _paired_table(mine, list(itertools.combinations(mine, 2)),
                                    f"McNemar's exact test between the values ({algorithm}, "
                                    "same draws):"), ""]
    return "\n".join(lines).rstrip()


def factor_bins(values: list, continuous: bool, bins: int = 5,
                order: list | None = None) -> tuple[list[str], list[int]]:
    """Labels and per-value bin indices: quantile bins of a continuous factor, else per value
    (in ``order``, the spec's, when given: sea states 0–4 read in their order)."""
    if not continuous:
        present = {v for v in values if v is not None}
        listed = [v for v in dict.fromkeys(order or []) if v in present]
        distinct = listed + sorted(present - set(listed), key=str)
        index = {v: i for i, v in enumerate(distinct)}
        return [str(v) for v in distinct], [index.get(v, -1) for v in values]
    numbers = np.asarray([v for v in values if v is not None], float)
    edges = np.unique(np.quantile(numbers, np.linspace(0, 1, bins + 1))) if numbers.size else []
    if len(edges) < 2:
        return ["all"], [0 if v is not None else -1 for v in values]
    labels = [f"[{lo:.3g}, {hi:.3g}]" for lo, hi in zip(edges[:-1], edges[1:])]
    return labels, [int(np.clip(np.searchsorted(edges, v, "right") - 1, 0, len(labels) - 1))
                    for v in values]


def _factor_section(campaign: Campaign, rows: list[dict], runs: dict[Arm, list[dict]],
                    plots: Path) -> str:
    continuous = continuous_columns(campaign.spec)
    factors = [name for name, _ in drawn_schema(campaign.spec)]
    if not factors:
        return ""
    lines = ["## Rates by varied factor", ""]
    for factor in factors:
        labels, index = factor_bins([r.get(factor) for r in rows], factor in continuous,
                                    order=listed_levels(campaign.spec, factor))
        bin_of = {r["run_id"]: i for r, i in zip(rows, index)}
        table = {arm.label: _binned(done, bin_of, len(labels)) for arm, done in runs.items()}
        lines += _factor_table(factor, labels, table)
        _plot_factor(plots / f"factor_{_slug(factor)}.png", factor, labels, table)
        lines.append(f"![{factor}]({PLOTS}/factor_{_slug(factor)}.png)\n")
    return "\n".join(lines)


def listed_levels(spec, column: str) -> list | None:
    """A choice or grid key's values as its column holds them, in the order the spec lists."""
    dist = spec.vary.get(column)
    if not isinstance(dist, (Choice, Grid)):
        return None
    values = dist.choice if isinstance(dist, Choice) else dist.grid
    return [json.dumps(v, sort_keys=True) if isinstance(v, (list, dict)) else v for v in values]


def _binned(rows: list[dict], bin_of: dict[str, int], count: int) -> dict[str, list[Rate]]:
    """Per outcome, the rate in each bin (bins shared by every algorithm)."""
    return {name: [rate([r for r in rows if bin_of[r["run_id"]] == b], name) for b in range(count)]
            for name in OUTCOMES}


def _factor_table(factor: str, labels: list[str], table: dict) -> list[str]:
    lines = [f"### `{factor}`", "", "| bin | " + " | ".join(
        f"{a} landed | {a} unsafe" for a in table) + " |", "|---|" + "---|---|" * len(table)]
    for b, label in enumerate(labels):
        cells = [f"{rates['landed'][b]} | {rates['unsafe'][b]}" for rates in table.values()]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines + [""]


def _plot_factor(path: Path, factor: str, labels: list[str], table: dict) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharex=True)
    x = np.arange(len(labels))
    for ax, (name, title) in zip(axes, OUTCOMES.items()):
        for j, (algorithm, rates) in enumerate(table.items()):
            values = np.array([r.value for r in rates[name]])
            err = np.array([[max(0.0, v - r.low), max(0.0, r.high - v)]
                            for v, r in zip(values, rates[name])]).T
            ax.errorbar(x + 0.08 * (j - (len(table) - 1) / 2), values, yerr=err, fmt="o",
                        capsize=3, label=algorithm)
        ax.set(title=title, ylim=(-0.05, 1.05), xticks=x, ylabel="rate")
        ax.set_xticklabels(labels, rotation=20, fontsize=8)
    axes[0].legend(fontsize=8)
    fig.suptitle(factor)
    fig.tight_layout()
    _save(fig, path)


def _save(fig, path: Path) -> None:
    import matplotlib.pyplot as plt
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


def _distributions(runs: dict[Arm, list[dict]], plots: Path) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(DISTRIBUTIONS), figsize=(3.6 * len(DISTRIBUTIONS), 3.6))
    lines = ["## Distributions", "", "| metric | algorithm | p5 | p50 | p95 | worst |", "|---|---|---:|---:|---:|---:|"]
    for ax, metric in zip(axes, DISTRIBUTIONS):
        for arm, done in runs.items():
            values = np.array([r[metric] for r in done if r.get(metric) is not None], float)
            values = values[np.isfinite(values)]
            if values.size:
                ax.hist(values, bins=30, histtype="step", label=arm.label)
                worst = values.min() if metric == "min_safety_margin_m" else values.max()
                p5, p50, p95 = np.percentile(values, [5, 50, 95])
                lines.append(f"| {metric} | {arm.label} | {p5:.3g} | {p50:.3g} | {p95:.3g} | "
                             f"{worst:.3g} |")
        ax.set_title(metric, fontsize=8)
        ax.set_ylabel("runs")
    for ax in axes:  # the first panel with data carries the legend (no touchdown: no speed)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
            break
    fig.tight_layout()
    _save(fig, plots / "distributions.png")
    return "\n".join(lines + ["", f"![distributions]({PLOTS}/distributions.png)"])


def _worst(campaign: Campaign, rows: list[dict]) -> str:
    done = [r for r in rows if r["error"] is None and r.get("min_safety_margin_m") is not None]
    worst = sorted(done, key=lambda r: (r["min_safety_margin_m"], r["run_id"]))[:WORST]
    lines = ["## Worst runs (lowest minimum safety margin)", "",
             "| run | landed | min margin (m) | violation steps | replay |", "|---|---|---:|---:|---|"]
    for r in worst:
        lines.append(f"| {r['run_id']} | {'yes' if r['landed'] else 'no'} | "
                     f"{r['min_safety_margin_m']:.3f} | {r['safety_violation_steps']} | "
                     f"`dmpc-codegen campaign replay {campaign.out_dir} {r['run_id']}` |")
    return "\n".join(lines)


def _errors(rows: list[dict]) -> str:
    failed = [r for r in rows if r["error"] is not None]
    if not failed:
        return ""
    return "\n".join(["## Runs that raised", ""] + [f"- `{r['run_id']}`: {r['error']}" for r in failed])


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in text).strip("_")
