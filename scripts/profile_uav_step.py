"""Where a distributed UAV step's time goes: exclusive per-phase timers over closed-loop landings.

    python scripts/profile_uav_step.py --config configs/solver/sea_state_3-vertical-fallback-40.yaml \\
        --backend compiled --solver-dir runs/bench-step/solvers/SET_KEY --landings 3

Flies seeds 0..L−1 (distributed, the config's horizon) and wraps every part of the UAV's turn
(``AgentTurn.act``: what ``bench step``'s UAV column times) in a timer that records its
*exclusive* solving-thread CPU time (``time.thread_time``; a shared machine's preemptions
are not in it) per step. Prints, per phase, the median-step and mean cost and the mean over
the tail steps (those at or above the p99 of the turn's total CPU), then what the tail steps
coincide with: (2)'s and (3)'s iterations, fallback solves, b̄ changes (P updates: a KKT
refactorization). With ``--cprofile FILE`` it also writes a cProfile of the landings.
Step 0 (solves from the set-up point) is left out, as in ``bench step``.
"""

from __future__ import annotations

import argparse
import cProfile
import time
from collections import defaultdict

import numpy as np

from dmpc_codegen.agents import distributed as module
from dmpc_codegen.agents import touchdown_window
from dmpc_codegen.backends import solver_factory
from dmpc_codegen.backends.fallback import FallbackSolver
from dmpc_codegen.config import load_config
from dmpc_codegen.roles import Role
from dmpc_codegen.sim.simulator import ClosedLoop, single_threaded_blas


class Phases:
    """Exclusive CPU time per named phase, per step (a stack subtracts nested phases)."""

    def __init__(self):
        self.stack: list[float] = []
        self.current: dict[str, float] = defaultdict(float)
        self.steps: list[dict[str, float]] = []

    def wrap(self, owner, attr: str, name: str) -> None:
        inner = getattr(owner, attr)

        def timed(*args, **kwargs):
            began = time.thread_time()
            self.stack.append(0.0)
            try:
                return inner(*args, **kwargs)
            finally:
                spent = time.thread_time() - began
                nested = self.stack.pop()
                self.current[name] += spent - nested
                if self.stack:
                    self.stack[-1] += spent

        setattr(owner, attr, timed)

    def end_step(self) -> None:
        self.steps.append(dict(self.current))
        self.current.clear()


def instrument_solver(phases: Phases, solver, label: str, coarse: bool) -> None:
    """The solver's numerical core (C or OSQP, and PIQP), and unless ``coarse`` its glue."""
    if isinstance(solver, FallbackSolver):
        if not coarse:
            phases.wrap(solver, "solve", f"{label} fallback wrapper")
        phases.wrap(solver.fallback, "solve", f"{label} PIQP fallback solve")
        solver = solver.primary
    if not coarse:
        phases.wrap(solver, "solve", f"{label} solver wrapper (Python)")
        phases.wrap(solver, "shift_warm_start", f"{label} warm-start shift")
    workspace = getattr(solver, "_workspace", None)
    if workspace is not None:  # compiled: the C call is θ ↦ data, KKT update and OSQP
        phases.wrap(workspace.module, "solve", f"{label} C solve (θ↦data + OSQP)")
    else:
        phases.wrap(solver.qp, "evaluate", f"{label} θ↦data (CasADi)")
        solver._native = _Native(solver._native)  # the binding's attributes are read-only
        phases.wrap(solver._native, "update_data_vec", f"{label} OSQP update q,l,u")
        phases.wrap(solver._native, "update_data_mat", f"{label} OSQP update P (refactor)")
        phases.wrap(solver._native, "solve", f"{label} OSQP solve")


class _Native:
    """The OSQP binding with assignable methods (everything else passes through)."""

    def __init__(self, native):
        self._inner = native
        self.update_data_vec, self.update_data_mat = native.update_data_vec, native.update_data_mat
        self.solve = native.solve

    def __getattr__(self, name):
        return getattr(self._inner, name)


TIMING_PHASES = (("touchdown_row", "deck timing: touchdown_row"),
                 ("contact_time", "deck timing: contact_time"),
                 ("descent_rates", "deck timing: descent_rates"))
MODULE_PHASES = (("vertical_theta", "θ of (2): d̄, b̄"),
                 ("horizontal_distances", "horizontal distances"),
                 ("attitude_commands", "attitude commands"),
                 ("plan_points", "plan points (info)"))


def instrument_module(phases: Phases, seen: dict, coarse: bool) -> None:
    """The agent module's functions (once per process; not when ``coarse``), and b̄ of every
    (2) θ into ``seen``."""
    for attr, name in () if coarse else MODULE_PHASES:
        phases.wrap(module, attr, name)
    for attr, name in () if coarse else TIMING_PHASES:
        phases.wrap(touchdown_window, attr, name)
    timed = module.vertical_theta

    def capture(*args, **kwargs):
        theta = timed(*args, **kwargs)
        seen["b"] = np.array(theta["b"], copy=True)
        return theta

    module.vertical_theta = capture


def instrument(phases: Phases, loop: ClosedLoop, coarse: bool) -> None:
    """Timers on the UAV's turn: with ``coarse`` only the numerical cores (the rest of the
    turn is one phase: the timers' own cost is then ~10 µs a step, not ~100)."""
    turn = loop.turns[Role.UAV]
    agent = turn.agent
    if coarse:
        phases.wrap(turn, "act", "Python: everything but the numerical cores")
        for planner, label in ((agent.horizontal, "(3)"), (agent.vertical, "(2)")):
            instrument_solver(phases, planner.solver, label, coarse)
        return
    phases.wrap(turn, "act", "turn: guard, plan record, apply, row fields")
    phases.wrap(agent, "step", "agent.step body")
    phases.wrap(agent.usv_plan, "update", "USV plan: receive")
    phases.wrap(agent.usv_plan, "predict", "USV plan: predict x̂_b")
    for attr in ("receive", "update", "theta", "info", "own_vertical"):
        phases.wrap(agent.deck, attr, f"deck: {attr}")
    if agent.deck.on:  # the touchdown timing's parts (landing.deck: predicted)
        for attr in ("_window", "_follows", "_deck_quiet", "_pad", "_rise_ahead", "_usable"):
            phases.wrap(agent.deck.timing, attr, f"deck timing: {attr}")
    for attr in ("update", "theta", "info"):
        phases.wrap(agent.disturbance, attr, "disturbance estimator")
    for planner, label in ((agent.horizontal, "(3)"), (agent.vertical, "(2)")):
        phases.wrap(planner, "solve", f"{label} Planner.solve glue")
        phases.wrap(planner.qp, "pack_theta", f"{label} θ pack")
        phases.wrap(planner.qp, "unpack", f"{label} unpack z")
        instrument_solver(phases, planner.solver, label, coarse)


def fly(config, backend: str, solver_dir, phases: Phases, seen: dict,
        coarse: bool = False) -> list[dict]:
    """One landing; per step the UAV side's facts (iterations, fallbacks, b̄ changed)."""
    loop = ClosedLoop(config, "distributed", solver_factory(backend, config, solver_dir))
    instrument(phases, loop, coarse)
    agent = loop.turns[Role.UAV].agent
    facts, previous_b = [], None
    steps = int(round(config.duration_s / config.sample_time))
    try:
        k, readings = 0, loop.read(0)
        while True:
            fallbacks = getattr(agent.vertical.solver, "fallbacks", 0)
            loop.step(k, readings)
            phases.end_step()
            b = seen["b"]
            facts.append({"it2": agent.vertical.last_result.iterations,
                          "it3": agent.horizontal.last_result.iterations,
                          "fallback": getattr(agent.vertical.solver, "fallbacks", 0) - fallbacks,
                          "b_changed": previous_b is not None and not np.array_equal(b, previous_b)})
            previous_b = b
            k += 1
            readings = loop.read(k)
            if loop.stop_reason(readings) or k >= steps:
                break
    finally:
        loop.close(last_step=k)
    return facts


TOTAL = "turn total"


def tables(steps: list[dict[str, float]], facts: list[dict]) -> str:
    """The phase table and the tail steps' facts (step 0 of each landing already left out)."""
    names = sorted({name for s in steps for name in s})
    us = {n: 1e6 * np.array([s.get(n, 0.0) for s in steps]) for n in names}
    total = sum(us.values())
    us[TOTAL] = total
    median_step = int(np.argsort(total)[len(total) // 2])
    tail = total >= np.percentile(total, 99)
    lines = [f"steps {len(total)}; turn CPU median {np.median(total):.0f} µs, p99 "
             f"{np.percentile(total, 99):.0f} µs, max {total.max():.0f} µs; tail = the "
             f"{int(tail.sum())} steps ≥ p99", "",
             "| phase | median step (µs) | mean (µs) | share of mean | tail mean (µs) | share of tail |",
             "|---|---:|---:|---:|---:|---:|"]
    order = sorted(names, key=lambda n: -us[n][tail].mean()) + [TOTAL]
    for n in order:
        v = us[n]
        lines.append(f"| {n} | {v[median_step]:.0f} | {v.mean():.0f} | "
                     f"{100 * v.mean() / total.mean():.1f} % | {v[tail].mean():.0f} | "
                     f"{100 * v[tail].mean() / total[tail].mean():.1f} % |")
    lines += ["", "| steps | (2) iterations mean / max | (3) iterations mean / max | "
              "(2) fallback solves | b̄ changed |", "|---|---|---|---|---|"]
    for label, mask in (("all", np.ones_like(tail)), ("tail (≥ p99)", tail)):
        chosen = [f for f, m in zip(facts, mask) if m]
        it2, it3 = (np.array([f[key] for f in chosen]) for key in ("it2", "it3"))
        lines.append(f"| {label} ({len(chosen)}) | {it2.mean():.1f} / {it2.max()} | "
                     f"{it3.mean():.1f} / {it3.max()} | "
                     f"{100 * np.mean([f['fallback'] for f in chosen]):.1f} % | "
                     f"{100 * np.mean([f['b_changed'] for f in chosen]):.1f} % |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/solver/sea_state_3-vertical-fallback-40.yaml")
    parser.add_argument("--backend", default="compiled")
    parser.add_argument("--solver-dir", default=None,
                        help="folder with <problem>_N<N>/ (the compiled backend)")
    parser.add_argument("--landings", type=int, default=3)
    parser.add_argument("--coarse", action="store_true",
                        help="time only the numerical cores, the rest as one phase")
    parser.add_argument("--cprofile", default=None, help="also write a cProfile here")
    args = parser.parse_args()
    base = load_config(args.config)
    phases, seen, facts = Phases(), {}, []
    instrument_module(phases, seen, args.coarse)
    profiler = cProfile.Profile() if args.cprofile else None
    with single_threaded_blas():
        for seed in range(args.landings):
            if profiler:
                profiler.enable()
            first = len(phases.steps)
            landing = fly(base.with_overrides({"seed": seed}), args.backend, args.solver_dir,
                          phases, seen, args.coarse)
            if profiler:
                profiler.disable()
            del phases.steps[first]  # step 0: solves from the set-up point
            facts += landing[1:]
    if profiler:
        profiler.dump_stats(args.cprofile)
    print(tables(phases.steps, facts))


if __name__ == "__main__":
    main()
