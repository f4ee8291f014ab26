"""The memory-bandwidth limit of an ADMM iteration, against generated solvers' measured time.

``dmpc-codegen bench bandwidth`` generates each (problem, N) in double and float (``--float``)
and measures, side by side, the time per ADMM iteration of cold-started solves of θ draws
near the nominal one (the solving thread's CPU time / iterations; the θ ↦ data map and the
call are in it).

The limit it is compared with: the bytes an iteration must move, over the bandwidth of the
memory they live in. :func:`working_set_bytes` counts every array an iteration touches once
(read, and written back where it is an output) — the least traffic, if each array crossed
the memory bus once per iteration; :func:`bytes_per_iteration` counts every pass over them
(each pass from memory, no reuse). The bandwidth is a numpy copy's (:func:`copy_bandwidth`)
at three sizes: in L2, in the last-level cache, far beyond it (DRAM); the bound uses the
smallest level the working set fits in (sizes from ``CACHE_LEVELS``). An iteration cannot be
faster than its working set at that bandwidth.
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
CACHE_LEVELS = (("L2", 1 << 20), ("L3", 32 << 20), ("DRAM", None))
"""(name, capacity in bytes) of this machine's memory levels (lscpu: AMD EPYC, 1 MiB L2 per
core, 32 MiB L3); the copy benchmark of a level moves half its capacity (DRAM: 256 MiB)."""
PRECISIONS = ("double", "float")
COLUMNS = ("problem", "N", "precision", "n", "m", "nnz(L)",
           "kB / iteration (working set / every pass)", "level", "bound (µs / it.)",
           "measured CPU (µs / it.)", "× bound", "× double time", "iterations (median)")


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


def working_set_bytes(s: WorkspaceSizes, real: int) -> float:
    """Bytes of the arrays an iteration touches, each once: L (values, rows, column
    pointers), D⁻¹, the permutation and the KKT solve's 3 work vectors; x, x_prev, q, Δx;
    z, z_prev, y, Δy, ρ, ρ⁻¹, l, u; plus the write-back of the 3 + 2 + 3 outputs."""
    k = s.n + s.m
    read = (s.nnz_l * (real + INDEX_BYTES) + (k + 1) * INDEX_BYTES + k * (real + INDEX_BYTES)
            + 3 * k * real + 4 * s.n * real + 8 * s.m * real)
    written = (3 * k + 2 * s.n + 3 * s.m) * real
    return float(read + written)


def copy_bandwidth(nbytes: int, repeats: int = 7) -> float:
    """Bytes per second a numpy copy of ``nbytes`` (read + write) moves, best of ``repeats``."""
    src = np.ones(max(1, nbytes // 16))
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


def level_bandwidths() -> dict[str, float]:
    """Copy bandwidth (bytes/s) per memory level of ``CACHE_LEVELS``."""
    return {name: copy_bandwidth(size // 2 if size else 256 << 20)
            for name, size in CACHE_LEVELS}


def bound_level(nbytes: float) -> str:
    """The smallest memory level ``nbytes`` fit in."""
    return next(name for name, size in CACHE_LEVELS if size is None or nbytes <= size)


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
    """precision ──► (CPU µs per iteration, median iterations): cold solves, interleaved."""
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
            # CPU time of this thread: on a shared machine the wall time counts the time
            # others' processes held the core, which no bandwidth bound can explain.
            began = time.thread_time()
            result = solver.solve(theta)
            seconds[precision] += time.thread_time() - began
            iterations[precision].append(result.iterations)
    return {p: (1e6 * seconds[p] / max(1, sum(iterations[p])),
                float(np.median(iterations[p]))) for p in PRECISIONS}


def bandwidth_rows(config: Config, names: Iterable[str], horizons: Iterable[int], root: Path,
                   solves: int, report: Callable[[str], None] = lambda line: None) -> dict:
    """The bandwidths (before and after the solves: the machine is shared) and one row per
    (problem, N, precision)."""
    pairs = [(name, int(h)) for h in horizons for name in names]
    folders = generated(config, pairs, root, report)
    before = level_bandwidths()
    measured = {}
    for name, horizon in pairs:
        measured[(name, horizon)] = measure(config, name, horizon, folders, solves)
        report(f"  {name} N={horizon} measured")
    after = level_bandwidths()
    bandwidths = {level: max(before[level], after[level]) for level in before}
    rows = []
    for name, horizon in pairs:
        check = config.solver.for_problem(name).check_termination
        times = measured[(name, horizon)]
        for precision in PRECISIONS:
            sizes = workspace_sizes(folders[(name, horizon, precision)])
            real = 4 if precision == "float" else 8
            working = working_set_bytes(sizes, real)
            level = bound_level(working)
            us, its = times[precision]
            rows.append({"problem": name, "N": horizon, "precision": precision,
                         "sizes": sizes, "working_set": working,
                         "streamed": bytes_per_iteration(sizes, real, check), "level": level,
                         "bound_us": 1e6 * working / bandwidths[level], "measured_us": us,
                         "vs_double": us / times["double"][0], "iterations": its})
    return {"bandwidths": bandwidths, "spread": {k: (before[k], after[k]) for k in before},
            "rows": rows}


def format_markdown(data: dict) -> str:
    levels = ", ".join(f"{name} {data['bandwidths'][name] / 1e9:.1f} GB/s (before / after "
                       f"{a / 1e9:.1f} / {b / 1e9:.1f})" for name, (a, b) in data["spread"].items())
    lines = [f"copy bandwidth (numpy, read + write, best of before and after): {levels}", "",
             "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for r in data["rows"]:
        s = r["sizes"]
        cells = [r["problem"], str(r["N"]), r["precision"], str(s.n), str(s.m), str(s.nnz_l),
                 f"{r['working_set'] / 1e3:.0f} / {r['streamed'] / 1e3:.0f}", r["level"],
                 f"{r['bound_us']:.1f}", f"{r['measured_us']:.1f}",
                 f"{r['measured_us'] / r['bound_us']:.1f}", f"{r['vs_double']:.2f}",
                 f"{r['iterations']:.0f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


BOUND_COLUMNS = ("target", "max N", "UAV problems (mean iterations; working set MB, level)",
                 "bound (ms)", "measured mean (ms)", "× bound")


def horizon_bounds(data: dict, solver_dir: str | Path, bandwidths: dict[str, float],
                   config: Config) -> list[dict]:
    """The bandwidth bound of each sparse target's time at its max N (``bench horizon``'s
    horizon.json and the folders it generated): per UAV problem, its working set × its mean
    iterations in that run at the bandwidth of the level it fits in, summed; compared with
    the criterion's mean (the per-step time; the outer compute time for the cascade's outer
    target)."""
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
        seconds, parts = 0.0, []
        for problem in chosen:
            folder = Path(solver_dir) / f"{problem}_N{_horizon_of(problem, result, at_max)}"
            manifest = folder / "manifest.json"
            if not manifest.is_file():
                continue
            real = 4 if '"precision": "float"' in manifest.read_text() else 8
            working = working_set_bytes(workspace_sizes(folder), real)
            level = bound_level(working)
            mean_its = at_max["qp_iterations"][problem]["mean"]
            seconds += working * mean_its / bandwidths[level]
            parts.append(f"{problem} ({mean_its:.0f}; {working / 1e6:.1f}, {level})")
        measured = (at_max["outer_ms"] if outer else at_max["uav_ms"])["mean"]
        if parts:
            rows.append({"target": f"{result['label']} {result['formulation']}",
                         "N": at_max["N"], "problems": ", ".join(parts),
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
        cells = [r["target"], str(r["N"]), r["problems"],
                 f"{r['bound_ms']:.1f}", f"{r['measured_ms']:.1f}",
                 f"{r['measured_ms'] / r['bound_ms']:.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
