"""``campaign report``: report.md and plots from a campaign's results table.

Per algorithm the landed rate and the rate of runs with any safety violation (Wilson 95 %),
McNemar's exact test between algorithms on the same draws, the rates binned by each varied
factor, the distributions of touchdown speed, distance and minimum margin, and the worst runs
with the command that replays each.
"""

from __future__ import annotations

import itertools
import json
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .runner import Campaign
from .stats import Rate, mcnemar_exact, wilson
from .spec import Choice, Grid
from .store import continuous_columns, drawn_schema, read_table

REPORT, PLOTS = "report.md", "plots"
OUTCOMES = {"landed": "landed", "unsafe": "any safety violation"}
DISTRIBUTIONS = ("touchdown_vertical_speed_mps", "touchdown_distance_m", "min_safety_margin_m")
WORST = 10


def outcome(row: dict, name: str) -> bool:
    """``landed``: the run landed; ``unsafe``: it had a safety-violation step."""
    if name == "landed":
        return bool(row.get("landed"))
    return (row.get("safety_violation_steps") or 0) > 0


def flown(rows: list[dict], algorithm: str) -> list[dict]:
    """The runs of ``algorithm`` that completed (a run that raised has no outcome)."""
    return [r for r in rows if r["algorithm"] == algorithm and r["error"] is None]


def rate(rows: list[dict], name: str) -> Rate:
    return wilson(sum(outcome(r, name) for r in rows), len(rows))


def write_report(campaign: Campaign, note: Callable[[str], None] = lambda line: None) -> Path:
    """Write ``report.md`` and ``plots/*.png`` into the campaign folder; returns the report.
    ``note``: told when the results table had to be rebuilt from the run records."""
    rows = read_table(campaign.out_dir, campaign.spec, note).to_pylist()
    algorithms = [a for a in campaign.spec.algorithms if any(r["algorithm"] == a for r in rows)]
    plots = campaign.out_dir / PLOTS
    plots.mkdir(exist_ok=True)
    sections = [_header(campaign, rows), _rates_table(rows, algorithms),
                _paired_table(rows, algorithms), _factor_section(campaign, rows, algorithms, plots),
                _distributions(rows, algorithms, plots), _worst(campaign, rows), _errors(rows)]
    path = campaign.out_dir / REPORT
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text("\n\n".join(s for s in sections if s) + "\n")
    os.replace(tmp, path)
    return path


def _header(campaign: Campaign, rows: list[dict]) -> str:
    spec = campaign.spec
    varied = ", ".join(f"`{k}`" for k in spec.vary) or "nothing"
    return (f"# Campaign report: {campaign.out_dir.name}\n\n{len(rows)} runs recorded of "
            f"the spec's {len(campaign.tasks)}; base `{spec.base}`, seed {spec.seed}, "
            f"{spec.runs} draws per algorithm{' per grid cell' if spec.grid_keys else ''}; "
            f"varied: {varied}. Intervals are Wilson 95 %.")


def _rates_table(rows: list[dict], algorithms: list[str]) -> str:
    lines = ["## Outcomes per algorithm", "",
             "| algorithm | runs | landed | any safety violation | errors |", "|---|---:|---|---|---:|"]
    for a in algorithms:
        done = flown(rows, a)
        errors = sum(r["algorithm"] == a and r["error"] is not None for r in rows)
        lines.append(f"| {a} | {len(done)} | {rate(done, 'landed')} | {rate(done, 'unsafe')} | {errors} |")
    return "\n".join(lines)


def _paired_table(rows: list[dict], algorithms: list[str]) -> str:
    if len(algorithms) < 2:
        return ""
    lines = ["## Paired comparison (McNemar's exact test on the same draws)", "",
             "| outcome | A | B | only A | only B | both | p-value |", "|---|---|---|---:|---:|---:|---:|"]
    for name, label in OUTCOMES.items():
        for a, b in itertools.combinations(algorithms, 2):
            by_draw = {r["draw"]: r for r in flown(rows, b)}
            pairs = [(r, by_draw[r["draw"]]) for r in flown(rows, a) if r["draw"] in by_draw]
            test = mcnemar_exact([outcome(x, name) for x, _ in pairs],
                                 [outcome(y, name) for _, y in pairs])
            lines.append(f"| {label} | {a} | {b} | {test.only_a} | {test.only_b} | "
                         f"{test.both} | {test.p_value:.3g} |")
    return "\n".join(lines)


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


def _factor_section(campaign: Campaign, rows: list[dict], algorithms: list[str],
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
        table = {a: _binned(flown(rows, a), bin_of, len(labels)) for a in algorithms}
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
            ax.errorbar(x + 0.08 * (j - 1), values, yerr=err, fmt="o", capsize=3, label=algorithm)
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


def _distributions(rows: list[dict], algorithms: list[str], plots: Path) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(DISTRIBUTIONS), figsize=(13, 3.6))
    lines = ["## Distributions", "", "| metric | algorithm | p5 | p50 | p95 | worst |", "|---|---|---:|---:|---:|---:|"]
    for ax, metric in zip(axes, DISTRIBUTIONS):
        for a in algorithms:
            values = np.array([r[metric] for r in flown(rows, a) if r.get(metric) is not None], float)
            values = values[np.isfinite(values)]
            if values.size:
                ax.hist(values, bins=30, histtype="step", label=a)
                worst = values.min() if metric == "min_safety_margin_m" else values.max()
                p5, p50, p95 = np.percentile(values, [5, 50, 95])
                lines.append(f"| {metric} | {a} | {p5:.3g} | {p50:.3g} | {p95:.3g} | {worst:.3g} |")
        ax.set(title=metric, ylabel="runs")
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
