"""The outputs of ``bench horizon``: the markdown table, horizon.json and the figures."""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path

import casadi
import osqp

from .horizon_evaluation import Target
from .horizon_sweep import sweep_description


def machine_info() -> dict:
    """Where the timings were taken (they mean little without it)."""
    return {"platform": platform.platform(), "processor": platform.processor(),
            "cpu_count": os.cpu_count(), "python": platform.python_version(),
            "osqp": osqp.__version__, "casadi": casadi.__version__,
            "loadavg": list(os.getloadavg()) if hasattr(os, "getloadavg") else None}


def format_table(results: list[dict], backend: str) -> str:
    """The markdown table: one row per target and formulation."""
    lines = ["| algorithm | formulation | backend | max N | × condensed | × paper (paper N) | "
             "time at max N, mean / median (ms) | USV side, mean / median (ms) |",
             "|---|---|---|---:|---:|---:|---:|---:|"]
    for r in results:
        e = r["at_max"] or {}
        stats = (e.get("outer_ms") if r["quantity"] == "outer" else e.get("uav_ms")) or {}
        usv = (e.get("usv_outer_ms") if r["quantity"] == "outer" else e.get("usv_ms")) or {}
        max_n = "none" if r["max_n"] is None else str(r["max_n"])
        if r["capped"]:
            max_n = f"≥ {max_n} (cap)"
        elif r["budget_exhausted"]:
            max_n = f"{max_n} (budget)"
        label = _label(r)
        ratio_b = "—" if r.get("ratio_to_baseline") is None else f"{r['ratio_to_baseline']:.1f}×"
        ratio_p = "—" if r.get("ratio_to_paper") is None else f"{r['ratio_to_paper']:.2f}×"
        lines.append(f"| {label} | {r['formulation']} | {'python' if r['formulation'] == 'condensed' else backend} | "
                     f"{max_n} | {ratio_b} | {ratio_p} ({r['paper_n']}) | "
                     f"{_pair(stats)} | {_pair(usv)} |")
    return "\n".join(lines)


def _label(r: dict) -> str:
    """The target, and for the cascade what its sweep held (older files lack "sweeps")."""
    if not r["fixed"]:
        return r["label"]
    sweeps = r.get("sweeps") or sweep_description(Target(r["algorithm"], r["quantity"]),
                                                  r["fixed"])
    return f"{r['label']} ({sweeps})"


def _pair(stats: dict) -> str:
    if not stats or stats.get("mean") is None:
        return "—"
    return f"{stats['mean']:.1f} / {stats['median']:.1f}"


def write_outputs(data: dict, out_dir, command: str | None = None) -> dict:
    """horizon.json, horizon.md (the table), horizon_scaling.png, fig5_histogram.png.

    Each file is written beside its final name and renamed into place, so an interrupted
    run leaves the previous file, never half a new one.
    """
    # matplotlib only when a figure is asked for.
    from .horizon_plots import plot_fig5, plot_scaling

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if command:
        data["command"] = command
    paths = {"json": out / "horizon.json", "table": out / "horizon.md",
             "scaling_plot": out / "horizon_scaling.png", "fig5_plot": out / "fig5_histogram.png"}
    _write_atomic(paths["json"], lambda tmp: tmp.write_text(json.dumps(data, indent=1) + "\n"))
    table = "\n".join(_table_header(data, command)) + format_table(data["results"],
                                                                   data["backend"]) + "\n"
    _write_atomic(paths["table"], lambda tmp: tmp.write_text(table))
    _write_atomic(paths["scaling_plot"], lambda tmp: plot_scaling(data, tmp))
    _write_atomic(paths["fig5_plot"], lambda tmp: plot_fig5(data, tmp))
    return {k: str(v) for k, v in paths.items()}


def _table_header(data: dict, command: str | None) -> list[str]:
    header = [f"# Horizon scaling at {data['rate_hz']:g} Hz", "",
              f"Criterion: mean and median of {data['settings']['iterations']} consecutive UAV "
              f"iterations < {data['deadline_ms']:.0f} ms (cascade outer: compute < "
              f"{data['outer_budget_ms']:.0f} ms = c·T_s, and per-step < T_s)"
              + (", timed as the UAV's QP solves' CPU time (--clock cpu)."
                 if data["settings"].get("clock") == "cpu" else "."), ""]
    return header + ([f"Command: `{command}`", ""] if command else [])


def _write_atomic(path: Path, write) -> None:
    tmp = path.with_name(f".{path.stem}.partial{path.suffix}")  # same suffix: same format
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
