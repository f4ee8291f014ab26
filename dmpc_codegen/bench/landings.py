"""Landing outcomes per algorithm and scenario: the table of the agents issue."""

from __future__ import annotations

from collections.abc import Callable, Iterable

from ..config import load_config
from ..sim.simulator import simulate, single_threaded_blas

COLUMNS = ("scenario", "algorithm", "landed", "landing time (s)", "touchdown speed (m/s)",
           "touchdown distance (m)", "violation steps", "min margin (m)",
           "iteration median / max (ms)", "x real time")


def landing_rows(scenarios: Iterable[str], algorithms: Iterable[str], backend: str,
                 solver_dir: str | None = None, progress: Callable = lambda: None) -> list[dict]:
    rows = []
    for scenario in scenarios:
        config = load_config(scenario)
        for algorithm in algorithms:
            with single_threaded_blas():
                summary = simulate(config, algorithm, backend, solver_dir).summary
            rows.append({"scenario": scenario, **summary})
            progress()
    return rows


def _fmt(value, digits: int = 2) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def format_markdown(rows: list[dict]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for r in rows:
        timing = r["iteration_ms"]
        cells = [r["scenario"].rsplit("/", 1)[-1], r["algorithm"], "yes" if r["landed"] else "no",
                 _fmt(r["landing_time_s"]), _fmt(r["touchdown_vertical_speed_mps"], 3),
                 _fmt(r["touchdown_distance_m"], 3), str(r["safety_violation_steps"]),
                 _fmt(r["min_safety_margin_m"], 3),
                 f"{_fmt(timing['median'])} / {_fmt(timing['max'])}",
                 _fmt(r["realtime_factor"], 1)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
