"""The memory-bandwidth limit of an ADMM iteration, against generated solvers' measured time.

``dmpc-codegen bench bandwidth`` generates each (problem, N) in double and float (``--float``)
and measures, side by side, the time per ADMM iteration of cold-started solves of θ draws
near the nominal one (solve time / iterations; the θ ↦ data map and the call are in it).
The limit it is compared with: the bytes one iteration touches, counted from the generated
workspace's array sizes (:func:`bytes_per_iteration`), over the memory bandwidth a plain
numpy copy reaches on this machine (:func:`copy_bandwidth`), once for arrays far beyond the
caches (DRAM) and once for arrays that fit in L2. An iteration cannot be faster than its
bytes at the bandwidth of wherever they live; at N ≳ 4000 the workspace outgrows L2.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import Config
from ..problems import build_problem
from .qp_scaling import perturbed_thetas

INDEX_BYTES = 4  # OSQPInt: int (no DLONG in generated solvers)
DRAM_BYTES = 256 << 20
L2_BYTES = 1 << 20
PRECISIONS = ("double", "float")
COLUMNS = ("problem", "N", "precision", "n", "m", "nnz(L)", "kB / iteration",
           "bound DRAM / L2 (µs / it.)", "measured (µs / it.)", "× DRAM bound",
           "× double time", "iterations (median)")


@dataclass(frozen=True)
class WorkspaceSizes:
    """Sizes of one generated OSQP workspace: variables, constraints, stored nonzeros."""

    n: int
    m: int
    nnz_l: int
    nnz_a: int
    nnz_p: int


def workspace_sizes(folder: Path) -> WorkspaceSizes:
    """Read n, m and nnz of L, A, P off ``<prefix>osqp_workspace.c``'s static arrays."""
    (source,) = Path(folder).glob("*osqp_workspace.c")
    sizes = {name: int(size) for name, size in
             re.findall(r"^\w+\s+\w+?osqp_(\w+)\[(\d+)\]", source.read_text(), flags=re.M)}
    return WorkspaceSizes(n=sizes["sol_x"], m=sizes["sol_y"], nnz_l=sizes["linsys_L_x"],
                          nnz_a=sizes["data_A_csc_x"], nnz_p=sizes["data_P_csc_x"])


def bytes_per_iteration(s: WorkspaceSizes, real: int, check_termination: int = 5) -> float:
    """Bytes an ADMM iteration of OSQP 1.x's direct (QDLDL) solver reads and writes, each
    array counted once per pass over it (no reuse from cache): the bound of a cold cache.

    Passes, from osqp_api.c/auxil.c/qdldl_interface.c (ρ a vector, as here): the KKT solve
    (permute in and out, L and Lᵀ solves over nnz(L) values + row indices and the column
    pointers, D⁻¹, the x̃/z̃ copies), the right-hand side and the x, z, y updates (9 n-vector
    and 27 m-vector passes); every ``check_termination`` iterations the residuals (A x, Aᵀ y,
    P x twice, ~10 vector passes). ρ updates (a refactorization) are left out.
    """
    entry = real + INDEX_BYTES
    k = s.n + s.m
    kkt = (2 * (2 * real + INDEX_BYTES) * k + 2 * (s.nnz_l * entry + k * (INDEX_BYTES + 2 * real))
           + 3 * real * k + 2 * real * s.n + 4 * real * s.m)
    vectors = (9 * s.n + 27 * s.m) * real
    check = (2 * s.nnz_a + 2 * s.nnz_p) * entry + 10 * k * real
    return float(kkt + vectors + check / max(1, check_termination))


def copy_bandwidth(nbytes: int, repeats: int = 7) -> float:
    """Bytes per second a numpy copy moves (read + write), best of ``repeats``."""
    src = np.ones(nbytes // 8)
    dst = np.empty_like(src)
    np.copyto(dst, src)
    loops = max(1, (64 << 20) // nbytes)
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(loops):
            np.copyto(dst, src)
        best = min(best, (time.perf_counter() - start) / loops)
    return 2 * src.nbytes / best


def generated(config: Config, pairs: list[tuple[str, int]], root: Path,
              report: Callable[[str], None]) -> dict[tuple[str, int, str], Path]:
    """(problem, N, precision) ──► the folder of its generated solver under ROOT/<precision>/."""
    from ..codegen.pipeline import generate_solvers  # CMake and CasADi codegen: only here

    folders = {}
    for precision in PRECISIONS:
        out = Path(root) / precision
        generate_solvers(config, pairs, out, use_float=precision == "float", jobs=1,
                         c_test=False, report=report)
        for name, horizon in pairs:
            folders[(name, horizon, precision)] = out / f"{name}_N{horizon}"
    return folders


def measure(config: Config, name: str, horizon: int, folders: dict, solves: int) -> dict:
    """precision ──► (µs per iteration, median iterations): cold solves, interleaved."""
    from ..backends.compiled import CompiledSolver

    qp = build_problem(name, config, horizon)
    settings = config.solver.for_problem(name)
    solvers = {p: CompiledSolver(qp, settings, folder=folders[(name, horizon, p)])
               for p in PRECISIONS}
    seconds = {p: 0.0 for p in PRECISIONS}
    iterations: dict[str, list[int]] = {p: [] for p in PRECISIONS}
    for theta in perturbed_thetas(qp, solves, seed=1):
        for precision, solver in solvers.items():
            solver.cold_start()
            result = solver.solve(theta)
            seconds[precision] += result.solve_time_s
            iterations[precision].append(result.iterations)
    return {p: (1e6 * seconds[p] / max(1, sum(iterations[p])),
                float(np.median(iterations[p]))) for p in PRECISIONS}


def bandwidth_rows(config: Config, names: Iterable[str], horizons: Iterable[int], root: Path,
                   solves: int, report: Callable[[str], None] = lambda line: None) -> dict:
    """The bandwidths and one row per (problem, N, precision)."""
    pairs = [(name, int(h)) for h in horizons for name in names]
    folders = generated(config, pairs, root, report)
    dram, l2 = copy_bandwidth(DRAM_BYTES), copy_bandwidth(L2_BYTES)
    rows = []
    for name, horizon in pairs:
        measured = measure(config, name, horizon, folders, solves)
        check = config.solver.for_problem(name).check_termination
        for precision in PRECISIONS:
            sizes = workspace_sizes(folders[(name, horizon, precision)])
            touched = bytes_per_iteration(sizes, 4 if precision == "float" else 8, check)
            us, its = measured[precision]
            rows.append({"problem": name, "N": horizon, "precision": precision,
                         "sizes": sizes, "bytes": touched, "bound_dram_us": 1e6 * touched / dram,
                         "bound_l2_us": 1e6 * touched / l2, "measured_us": us,
                         "vs_double": us / measured["double"][0], "iterations": its})
        report(f"  {name} N={horizon} measured")
    return {"dram_gb_s": dram / 1e9, "l2_gb_s": l2 / 1e9, "rows": rows}


def format_markdown(data: dict) -> str:
    lines = [f"copy bandwidth (numpy, read + write): DRAM {data['dram_gb_s']:.1f} GB/s "
             f"({DRAM_BYTES >> 20} MB arrays), L2 {data['l2_gb_s']:.1f} GB/s "
             f"({L2_BYTES >> 20} MB arrays)", "",
             "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for r in data["rows"]:
        s = r["sizes"]
        cells = [r["problem"], str(r["N"]), r["precision"], str(s.n), str(s.m), str(s.nnz_l),
                 f"{r['bytes'] / 1e3:.0f}",
                 f"{r['bound_dram_us']:.1f} / {r['bound_l2_us']:.1f}",
                 f"{r['measured_us']:.1f}", f"{r['measured_us'] / r['bound_dram_us']:.1f}",
                 f"{r['vs_double']:.2f}", f"{r['iterations']:.0f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


BOUND_COLUMNS = ("target", "max N", "UAV problems (mean iterations)", "MB / iteration",
                 "bound at DRAM bandwidth (ms)", "measured mean (ms)", "× bound")


def horizon_bounds(data: dict, solver_dir: str | Path, bandwidth: float,
                   config: Config) -> list[dict]:
    """The bandwidth bound of each sparse target's time at its max N (``bench horizon``'s
    horizon.json and the folders it generated): per UAV problem, bytes per iteration × its
    mean iterations in that run, summed; compared with the criterion's mean (the per-step
    time; the outer compute time for the cascade's outer target)."""
    from ..agents import required_solvers
    from ..roles import Role

    rows = []
    for result in data["results"]:
        at_max = result.get("at_max")
        if result["formulation"] == "condensed" or not at_max:
            continue
        outer = result["quantity"] == "outer"
        cascade = result["algorithm"] == "cascade"
        uav = {name for name, _ in required_solvers(result["algorithm"], config,
                                                    roles=(Role.UAV,))}
        chosen = [p for p in sorted(at_max["qp_iterations"]) if p in uav
                  and (not cascade or p.startswith("inner_") != outer)]
        touched, seconds, parts = 0.0, 0.0, []
        for problem in chosen:
            folder = Path(solver_dir) / f"{problem}_N{_horizon_of(problem, result, at_max)}"
            manifest = folder / "manifest.json"
            if not manifest.is_file():
                continue
            real = 4 if '"precision": "float"' in manifest.read_text() else 8
            per_iteration = bytes_per_iteration(workspace_sizes(folder), real)
            mean_its = at_max["qp_iterations"][problem]["mean"]
            touched += per_iteration
            seconds += per_iteration * mean_its / bandwidth
            parts.append(f"{problem} ({mean_its:.0f})")
        measured = (at_max["outer_ms"] if outer else at_max["uav_ms"])["mean"]
        if parts:
            rows.append({"target": f"{result['label']} {result['formulation']}",
                         "N": at_max["N"], "problems": ", ".join(parts), "bytes": touched,
                         "bound_ms": 1e3 * seconds, "measured_ms": measured})
    return rows


def _horizon_of(problem: str, result: dict, at_max: dict) -> int:
    """The N a problem ran at in one evaluation of a sweep (see horizon_sweep.configure)."""
    n = at_max["N"]
    if result["quantity"] == "inner" and not problem.startswith("inner_"):
        return max(result["fixed"]["outer_horizon"], n)
    if result["quantity"] == "outer" and problem.startswith("inner_"):
        return min(result["fixed"]["inner_horizon"], n)
    return n


def format_bounds(rows: list[dict]) -> str:
    lines = ["| " + " | ".join(BOUND_COLUMNS) + " |", "|" + "---|" * len(BOUND_COLUMNS)]
    for r in rows:
        cells = [r["target"], str(r["N"]), r["problems"], f"{r['bytes'] / 1e6:.1f}",
                 f"{r['bound_ms']:.1f}", f"{r['measured_ms']:.1f}",
                 f"{r['measured_ms'] / r['bound_ms']:.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
