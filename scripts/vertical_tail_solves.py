"""The slowest solves of problem (2) in closed-loop landings, and what they coincide with.

    python scripts/vertical_tail_solves.py --seeds 4 [--config configs/scenarios/sea_state_3.yaml]

Flies each seed's landing (python backend, the config's algorithm or --algorithm), replays
its solves of (2) through a fresh solver of the same settings and prints the slowest ones
(solving thread's CPU time) with their ADMM iterations, the step, whether b̄ changed (a P
update, i.e. a KKT refactorization), the measured (h, w) and OSQP's ρ updates in that solve,
then the share of solves over 100 iterations. Used to tell a refactorization, a cold start
and an iteration tail apart (README: Benchmarks, the vertical QP's tail).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from dmpc_codegen.backends import make_solver
from dmpc_codegen.bench.problem_replay import record
from dmpc_codegen.problems import build_problem


def tail_rows(config: str, algorithm: str | None, seeds: int) -> list[tuple]:
    rows = []
    for seed in range(seeds):
        sequence = record(config, algorithm, "vertical", seed)
        qp = build_problem("vertical", sequence.config, sequence.horizon)
        # OSQP's own tail (its ρ updates below): the bare solver, never a configured fallback.
        solver = make_solver("python", qp, sequence.config.solver.for_problem("vertical"))
        previous_b, step = None, 0
        for kind, value in sequence.events:
            if kind == "shift":
                solver.shift_warm_start(value)
                continue
            fields = qp.theta_layout.unpack(value)
            changed = previous_b is not None and not np.array_equal(fields["b"], previous_b)
            previous_b = fields["b"].copy()
            began = time.thread_time()
            result = solver.solve(value)
            ms = 1e3 * (time.thread_time() - began)
            rows.append((ms, result.iterations, seed, step, changed, *fields["x0"],
                         solver._native.info.rho_updates))
            step += 1
    return sorted(rows, reverse=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/scenarios/sea_state_3.yaml")
    parser.add_argument("--algorithm", default="distributed")
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--top", type=int, default=12)
    args = parser.parse_args()
    rows = tail_rows(args.config, args.algorithm, args.seeds)
    print("| CPU ms | iterations | seed | solve | b̄ changed | h (m) | w (m/s) | ρ updates |")
    print("|---|---|---|---|---|---|---|---|")
    for ms, its, seed, step, changed, h, w, rho in rows[:args.top]:
        print(f"| {ms:.1f} | {its} | {seed} | {step} | {'yes' if changed else 'no'} | "
              f"{h:.2f} | {w:.2f} | {rho} |")
    iterations = np.array([r[1] for r in rows])
    print(f"\n{len(rows)} solves; iterations p99 {np.percentile(iterations, 99):.0f}, max "
          f"{iterations.max()}; {100 * (iterations > 100).mean():.0f} % over 100; "
          f"{sum(r[4] for r in rows)} with a change of b̄")


if __name__ == "__main__":
    main()
