"""Step times at the flight horizons: per-step UAV and USV compute over many landings.

For every scenario, algorithm and backend, the landing is flown with seeds 0..L−1 at the
scenario's own horizons (N = 100; the cascade's outer 170, inner 60) and every step's UAV
and USV times (``agent.step``: the QP updates and solves, the messages) are pooled: median,
p99 and max; beside them the CPU time of the UAV's whole turn (its thread's: the solves and
the agent's Python around them) and of each side's solves alone. Step 0 is left out of the
pooled figures and reported on its own: its solves start from the set-up point (a vehicle
runs it before it engages). The cascade's outer
problems run in a worker thread, so its landings are paced in real time (each step starts
T_s after the previous one) and its outer compute times are reported as well.

Runs are interleaved (seed, scenario, algorithm, backend), so every figure of one
invocation shares the machine's load; compare ratios within one table. Compiled solvers are
generated once per distinct QP set under ``ROOT/<set key>/`` (the campaign's key: the
QPs' fingerprints and the solver settings) and reused by later invocations.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from ..agents import required_solvers
from ..backends import solver_factory
from ..campaign.solvers import HASH_CHARS, set_key
from ..config import Config, load_config
from ..record.stats import sample_stats
from ..roles import Role
from ..sim.simulator import simulate, single_threaded_blas
from .pacing import Pacer
from .solve_clock import SIDES, SolveClock

STATS = ("median", "p99", "max")
COLUMNS = ("scenario", "algorithm", "backend", "landings", "landed", "steps", "UAV median / p99 / max (ms)",
           "USV median / p99 / max (ms)", "UAV step CPU median / p99 / max (ms)",
           "UAV solves CPU median / p99 / max (ms)",
           "USV solves CPU median / p99 / max (ms)", "UAV step 0 (ms, median)",
           "UAV outer median / p99 / max (ms)")


def solver_folder(config: Config, algorithms: Iterable[str], root: str | Path,
                  report: Callable[[str], None] = lambda line: None) -> Path:
    """The compiled solvers of ``algorithms`` on ``config``: generated under ROOT/<set key>/
    unless current there already."""
    from ..codegen.pipeline import generate_solvers  # CMake and CasADi codegen: only here

    pairs = sorted({p for algorithm in algorithms for p in required_solvers(algorithm, config)})
    folder = Path(root) / set_key(config, pairs)[:HASH_CHARS]
    generate_solvers(config, pairs, folder, jobs=2, c_test=False, report=report)
    return folder


def timed_landing(config: Config, algorithm: str, backend: str, solver_dir) -> dict:
    """One landing's per-step times (ms) of both sides (wall, and the solves' CPU time), the
    UAV turn's CPU time (the solves and the agent's Python around them), and the cascade's
    outer times."""
    pacer = Pacer(config.sample_time) if algorithm == "cascade" else None
    clock = SolveClock(solver_factory(backend, config, solver_dir), config, algorithm)
    cpu: list[dict[str, float]] = []
    loops: list = []

    def take() -> None:
        cpu.append({**clock.take(), "uav_step": loops[0].turn_cpu_ms[Role.UAV]})

    def pace(row: dict) -> bool:
        take()
        if pacer is not None:
            pacer((row["uav_ms"] + row["usv_ms"]) / 1e3)
        return False

    with single_threaded_blas():
        run = simulate(config, algorithm, solvers=clock, stop=pace, on_loop=loops.append)
    if len(cpu) < len(run.rows) - 1:  # ``stop`` did not see a touchdown's (or hold's) row
        take()
    rows = run.rows[:-1]
    times = {side: [r[f"{side}_ms"] for r in rows] for side in SIDES}
    solve_cpu = {f"{side}_cpu": [c[side] for c in cpu] for side in SIDES}
    outer = [1e3 * s for s in run.counters["uav"].get("outer_compute_s", [])]
    return {**times, **solve_cpu, "uav_step_cpu": [c["uav_step"] for c in cpu], "outer": outer,
            "landed": bool(run.summary.landed)}


def step_runs(scenarios: Iterable[str], algorithms: Iterable[str], backends: Iterable[str],
              landings: int, solver_root: str | Path, progress: Callable = lambda: None,
              report: Callable[[str], None] = lambda line: None) -> dict[tuple, list[dict]]:
    """(scenario, algorithm, backend) ──► its timed landings, interleaved."""
    configs = {path: load_config(path) for path in scenarios}
    algorithms, backends = list(algorithms), list(backends)
    folders = {path: (solver_folder(config, algorithms, solver_root, report)
                      if "compiled" in backends else None) for path, config in configs.items()}
    runs: dict[tuple, list[dict]] = {}
    for seed in range(landings):
        for path, config in configs.items():
            seeded = config.with_overrides({"seed": seed})
            for algorithm in algorithms:
                for backend in backends:
                    runs.setdefault((path, algorithm, backend), []).append(
                        timed_landing(seeded, algorithm, backend, folders[path]))
                    progress()
    return runs


def step_row(key: tuple, landings: list[dict]) -> dict:
    """Pooled statistics of one (scenario, algorithm, backend), step 0 left out."""
    scenario, algorithm, backend = key
    pooled = {side: [t for run in landings for t in run.get(side, [])[1:]]
              for side in (*SIDES, "uav_step_cpu", *(f"{side}_cpu" for side in SIDES))}
    outer = [t for run in landings for t in run["outer"][1:]]
    return {"scenario": Path(scenario).stem, "algorithm": algorithm, "backend": backend,
            "landings": len(landings), "steps": len(pooled["uav"]),
            "landed": sum(run["landed"] for run in landings),
            **{side: sample_stats(values, STATS) for side, values in pooled.items()},
            "uav_step0": float(np.median([run["uav"][0] for run in landings])),
            "outer": sample_stats(outer, STATS) if outer else None}


def step_rows(runs: dict[tuple, list[dict]]) -> list[dict]:
    return [step_row(key, landings) for key, landings in runs.items()]


def _triple(stats: dict | None) -> str:
    if not stats or stats["median"] is None:
        return "–"
    return " / ".join(f"{stats[name]:.2f}" for name in STATS)


def format_markdown(rows: list[dict]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for r in rows:
        cells = [r["scenario"], r["algorithm"], r["backend"], str(r["landings"]),
                 str(r["landed"]), str(r["steps"]), _triple(r["uav"]), _triple(r["usv"]),
                 _triple(r["uav_step_cpu"]), _triple(r["uav_cpu"]), _triple(r["usv_cpu"]), f"{r['uav_step0']:.2f}",
                 _triple(r["outer"])]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
