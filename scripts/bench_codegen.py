#!/usr/bin/env python3
"""Compiled (generated C) vs interpreted OSQP: median solve time side by side.

    .venv/bin/python scripts/bench_codegen.py --horizons 100,1000 --out runs/bench_generated

Generates (or reuses, when up to date) every requested solver in --out, then solves the same
sequence of θ (perturbed around the nominal one, warm-started) with both backends and prints
a markdown table.  Solve time is the backends' ``solve_time_s``: θ ──► QP data ──► OSQP solve.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from dmpc_codegen.backends import make_solver
from dmpc_codegen.bench.qp_scaling import perturbed_thetas
from dmpc_codegen.codegen import generate_solvers
from dmpc_codegen.config import load_config
from dmpc_codegen.problems import PROBLEM_NAMES, build_problem


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/paper.yaml")
    parser.add_argument("--problems", default=",".join(PROBLEM_NAMES))
    parser.add_argument("--horizons", default="100,1000")
    parser.add_argument("--solves", type=int, default=100)
    parser.add_argument("--out", default="generated")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
    config = load_config(args.config)
    names = [n for n in args.problems.split(",") if n]
    horizons = [int(h) for h in args.horizons.split(",") if h]
    start = time.perf_counter()
    generate_solvers(config, [(n, h) for h in horizons for n in names], args.out,
                     jobs=args.jobs, c_test=False,
                     report=lambda line: print(line, file=sys.stderr))
    print(f"generate + compile: {time.perf_counter() - start:.1f} s", file=sys.stderr)
    print("| problem | N | interpreted median (ms) | compiled median (ms) | ratio | "
          "iterations (median) | max abs diff z |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for horizon in horizons:
        for name in names:
            qp = build_problem(name, config, horizon)
            thetas = perturbed_thetas(qp, args.solves)
            solvers = {b: make_solver(b, qp, config.solver, generated_dir=args.out)
                       if b == "compiled" else make_solver(b, qp, config.solver)
                       for b in ("python", "compiled")}
            times = {b: [] for b in solvers}
            iterations, diff = [], 0.0
            for theta in thetas:
                results = {b: s.solve(theta) for b, s in solvers.items()}
                for b, r in results.items():
                    times[b].append(r.solve_time_s)
                iterations.append(results["compiled"].iterations)
                if results["python"].ok and results["compiled"].ok:
                    diff = max(diff, float(np.abs(results["python"].z - results["compiled"].z).max()))
            med = {b: float(np.median(t[5:])) * 1e3 for b, t in times.items()}
            print(f"| {name} | {horizon} | {med['python']:.3f} | {med['compiled']:.3f} | "
                  f"{med['compiled'] / med['python']:.2f} | {np.median(iterations):.0f} | "
                  f"{diff:.1e} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
