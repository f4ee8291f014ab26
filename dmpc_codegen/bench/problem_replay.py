"""One problem's solves from closed-loop landings, replayed through solver variants side by side.

A landing is flown once per scenario and seed with the config as given (python backend);
every solve of ``problem`` (its θ) and every shift of its warm start is recorded. The
sequence is then replayed through each variant — an entry of ``solver.problems.<problem>``
(OSQP settings, a reformulation, another backend) — one θ at a time across all variants,
so they share the machine's load and each keeps its own warm-start chain. The same θ
sequence for every variant isolates the solver from the closed loop (the landing a variant
would fly itself is ``bench landings`` with that config).

Accuracy is measured against an independent precise solve of each θ (PIQP, eps 1e-9, on
the paper's formulation): |u_0 − u_0*|, the first input, which is what the vehicle applies;
and against the first variant's u_0 on the same θ (what changing the variant changes).

A variant may also set ``precision: double|float`` — not a config key but the bench's: the
problem is then solved by a generated C solver (the compiled backend) of that precision,
generated once under ``solver_dir/<variant>/<key>/`` (key: the solver's manifest) and
reused by later runs; ``backend: compiled`` alone means double.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import hashlib
import json
import re

import numpy as np
import yaml

from ..backends import make_solver, problem_solver, solver_factory
from ..config import Config, SolverParams, load_config
from ..errors import ConfigError
from ..problems import build_problem
from ..record.stats import sample_stats
from ..sim.simulator import simulate, single_threaded_blas

VERTICAL_VARIANTS = (
    "default:", "rho 1:rho=1.0", "rho 0.03:rho=0.03", "alpha 1.0:alpha=1.0", "alpha 1.8:alpha=1.8",
    "sigma 1e-4:sigma=1.0e-4", "scaling 0:scaling=0", "adaptive rho every 10:adaptive_rho_interval=10",
    "check every 1:check_termination=1", "eps 1e-4:eps_abs=1.0e-4,eps_rel=1.0e-4",
    "relaxed stage-0 rows:relax_initial_rows=true", "gate by bounds:height_gate=bounds",
    "gate by bounds + relaxed:height_gate=bounds,relax_initial_rows=true", "piqp:backend=piqp",
    "relaxed, fallback after 40:relax_initial_rows=true,max_iter=40,fallback=piqp,"
    "duality_gap_eps=1.0e-3,piqp_kkt_solver=sparse_ldlt")
"""The levers of issue 21 on problem (2), what ``bench replay`` runs without ``--variant``."""
PRECISE = SolverParams(eps_abs=1e-9, eps_rel=1e-9)
PRECISIONS = ("double", "float")
"""Values of a variant's ``precision`` key (the generated C solver's real type)."""
DEFAULT_SOLVER_DIR = "runs/bench-replay/solvers"
STATS = ("mean", "p99", "max")
COLUMNS = ("scenario", "variant", "solves", "failed", "iterations mean / p99 / max",
           "time mean / p99 / max (ms)", "× default time mean / p99", "|u0 − u0*| p99 / max",
           "|u0 − u0 of first| p99 / max")
_SAMPLES = ("iterations", "ms", "u0_error", "u0_diff")


@dataclass
class Sequence:
    """One landing's solves of the problem: ('solve', θ) and ('shift', n) in order."""

    label: str
    config: Config
    horizon: int
    events: list[tuple[str, object]] = field(default_factory=list)


def parse_variant(text: str) -> tuple[str, dict]:
    """'label:key=value,key=value' ──► (label, entry); values are YAML scalars."""
    label, _, body = text.partition(":")
    entry = {}
    for item in filter(None, (part.strip() for part in body.split(","))):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--variant {text!r}: expected key=value, got {item!r}")
        entry[key.strip()] = yaml.safe_load(value)
    return label.strip() or "default", entry


def record(scenario: str, algorithm: str | None, problem: str, seed: int) -> Sequence:
    """Fly one landing and keep every solve and shift of ``problem``."""
    config = load_config(scenario).with_overrides({"seed": seed})
    base = solver_factory("python", config)
    sequence = Sequence(f"{Path(scenario).stem} seed {seed}", config, 0)

    def factory(name: str, horizon: int):
        solver = base(name, horizon)
        if name != problem:
            return solver
        sequence.horizon = horizon
        solve, shift = solver.solve, solver.shift_warm_start

        def recorded_solve(theta):
            sequence.events.append(("solve", np.array(theta, dtype=float)))
            return solve(theta)

        def recorded_shift(steps):
            sequence.events.append(("shift", steps))
            return shift(steps)

        solver.solve, solver.shift_warm_start = recorded_solve, recorded_shift
        return solver

    with single_threaded_blas():
        simulate(config, algorithm, solvers=factory)
    return sequence


def split_entry(text_label: str, entry: dict) -> tuple[dict, str | None]:
    """(the solver.problems.<problem> entry, the precision or None) of one variant."""
    entry = dict(entry)
    precision = entry.pop("precision", None)
    if precision is None:
        return entry, None
    if precision not in PRECISIONS:
        raise ConfigError(f"--variant {text_label!r}: precision must be double or float, "
                          f"got {precision!r}")
    if entry.get("backend", "compiled") != "compiled":
        raise ConfigError(f"--variant {text_label!r}: precision needs the compiled backend, "
                          f"got backend={entry['backend']!r}")
    return {**entry, "backend": "compiled"}, precision


def _variant_solver(sequence: Sequence, problem: str, label: str, entry: dict,
                    solver_dir: str | Path):
    entry, precision = split_entry(label, entry)
    config = sequence.config.with_overrides({f"solver.problems.{problem}": entry}) \
        if entry else sequence.config
    qp = build_problem(problem, config, sequence.horizon)
    chosen = config.solver.backend_for(problem) or "python"
    options = {}
    if chosen == "compiled":
        options["generated_dir"] = _generated_folder(qp, config.solver.for_problem(problem),
                                                     label, precision == "float", solver_dir)
    return qp, problem_solver(chosen, qp, config, **options)


def _generated_folder(qp, settings, label: str, use_float: bool, solver_dir: str | Path) -> Path:
    """Generate (once) the C solver of ``qp``, into one folder per distinct manifest, so a
    loaded extension is never rebuilt under the running process."""
    from ..codegen.pipeline import generate_solver, wanted_manifest  # the codegen stack

    wanted = json.dumps(wanted_manifest(qp, settings, use_float=use_float), sort_keys=True)
    key = hashlib.sha256(wanted.encode()).hexdigest()[:12]
    out = Path(solver_dir) / (re.sub(r"[^\w.-]+", "_", label).strip("_") or "variant") / key
    generate_solver(qp, settings, out, use_float=use_float)
    return out


def _first_input(qp, result) -> float:
    """u_0's first entry: of 'u', or of the first input block ('u_h' in problem (1))."""
    if not result.ok:
        return float("nan")
    inputs = next(name for name in qp.spec.blocks if name.startswith("u"))
    return float(qp.unpack(result.z)[inputs][0, 0])


def replay(sequence: Sequence, problem: str, variants: list[tuple[str, dict]],
           solver_dir: str | Path = DEFAULT_SOLVER_DIR) -> dict:
    """label ──► {'iterations', 'ms', 'u0_error', 'u0_diff', 'failed'} over the solves."""
    solvers = {label: _variant_solver(sequence, problem, label, entry, solver_dir)
               for label, entry in variants}
    truth_qp = build_problem(problem, sequence.config, sequence.horizon)
    truth = make_solver("piqp", truth_qp, PRECISE)
    out = {label: {**{key: [] for key in _SAMPLES}, "failed": 0} for label in solvers}
    for kind, value in sequence.events:
        if kind == "shift":
            for _, solver in solvers.values():
                solver.shift_warm_start(value)
            continue
        reference = _first_input(truth_qp, truth.solve(value))
        first = None
        for label, (qp, solver) in solvers.items():
            result = solver.solve(value)
            u0 = _first_input(qp, result)
            first = u0 if first is None else first
            run = out[label]
            run["iterations"].append(result.iterations)
            run["ms"].append(result.solve_time_s * 1e3)
            run["u0_error"].append(abs(u0 - reference))
            run["u0_diff"].append(abs(u0 - first))
            run["failed"] += not result.ok
    return out


def replay_rows(scenarios: Iterable[str], algorithm: str | None, problem: str, seeds: int,
                variants: list[tuple[str, dict]], progress: Callable = lambda: None,
                solver_dir: str | Path = DEFAULT_SOLVER_DIR) -> list[dict]:
    """One row per scenario and variant, pooled over the scenario's seeds."""
    scenarios = list(scenarios)
    for label, entry in variants:  # a bad entry is an error before any landing is flown
        entry, _ = split_entry(label, entry)
        load_config(scenarios[0]).with_overrides({f"solver.problems.{problem}": entry})
    rows = []
    for scenario in scenarios:
        pooled = {label: {**{key: [] for key in _SAMPLES}, "failed": 0} for label, _ in variants}
        for seed in range(seeds):
            runs = replay(record(scenario, algorithm, problem, seed), problem, variants,
                          solver_dir)
            for label, run in runs.items():
                for key in _SAMPLES:
                    pooled[label][key] += run[key]
                pooled[label]["failed"] += run["failed"]
            progress()
        rows += _scenario_rows(Path(scenario).stem, pooled)
    return rows


def _scenario_rows(scenario: str, pooled: dict) -> list[dict]:
    base = sample_stats(next(iter(pooled.values()))["ms"], STATS)
    rows = []
    for label, run in pooled.items():
        ms = sample_stats(run["ms"], STATS)
        rows.append({"scenario": scenario, "variant": label, "solves": len(run["ms"]),
                     "failed": run["failed"],
                     "iterations": sample_stats(run["iterations"], STATS), "ms": ms,
                     "ratio": (ms["mean"] / base["mean"], ms["p99"] / base["p99"]),
                     "u0_error": sample_stats(run["u0_error"], ("p99", "max")),
                     "u0_diff": sample_stats(run["u0_diff"], ("p99", "max"))})
    return rows


def format_markdown(rows: list[dict]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for r in rows:
        it, ms, err, diff = r["iterations"], r["ms"], r["u0_error"], r["u0_diff"]
        cells = [r["scenario"], r["variant"], str(r["solves"]), str(r["failed"]),
                 f"{it['mean']:.1f} / {it['p99']:.0f} / {it['max']:.0f}",
                 " / ".join(f"{ms[k]:.2f}" for k in STATS),
                 f"{r['ratio'][0]:.2f} / {r['ratio'][1]:.2f}",
                 f"{err['p99']:.1e} / {err['max']:.1e}",
                 f"{diff['p99']:.1e} / {diff['max']:.1e}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
