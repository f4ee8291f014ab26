"""The code generation pipeline, one stage per module:

    build problem ─► set up folder ─► generate OSQP ─► generate CasADi data map
                  ─► write wrapper from templates ─► write CMake ─► compile ─► manifest
                  [─► cross-compile (cross.py)]  ... all folders ─► one C test (multi.py)

:func:`generate_solver` runs it for one ParametricQP; :func:`generate_solvers` runs it for
several (problem, horizon) pairs of a config, compiling up to ``jobs`` at a time while the next
folder's sources are generated, and finally links all solvers of the output folder into one
C test program.  A folder whose manifest equals what would be written now is skipped.
"""

from __future__ import annotations

import tempfile
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from collections.abc import Callable, Iterable

import casadi as ca
import scipy.sparse as sp

from ..config import Config, config_hash
from ..errors import CodegenError, ProblemError
from ..problems import build_problem
from . import build as build_stage
from .artifacts import artifact_problems, host_artifacts, record_artifacts
from .build import BuildCancel
from .casadi_sources import generate_data_map
from . import cross
from .cmake import write_solver_cmake
from .folder import (MANIFEST, clean_builds, clean_dir, default_out_dir, extension_module_name,
                     folder_name, remove_file, source_size, symbol_prefix, sync_tree)
from .manifest import is_current, make_manifest, read_manifest, write_manifest
from .multi import multi_solver_test
from .osqp_sources import choose_parameters, generate_osqp, osqp_version
from .ownership import owned_output_dir
from .wrapper import solver_context, templates_hash, write_wrapper

Report = Callable[[str], None]
# Not compared when deciding whether a folder is current (config_hash: see _prepare).
_NOT_COMPARED = ("config_hash", "artifacts", "targets")


@dataclass
class SolverBuild:
    """One solver build job: the generated folder, its manifest and what each step took."""

    problem: str
    horizon: int
    folder: Path
    manifest: dict
    skipped: bool
    generate_s: float = 0.0
    build_s: float = 0.0
    changed_files: int = 0
    cross_s: dict[str, float | None] = field(default_factory=dict)  # None: up to date

    @property
    def source_files(self) -> int:
        return source_size(self.folder)[0]

    @property
    def source_bytes(self) -> int:
        return source_size(self.folder)[1]


# ── one solver ──────────────────────────────────────────────────────────────────────────

def wanted_manifest(qp, settings, *, use_float: bool = False, parameters: str = "auto",
                    config_hash_: str | None = None) -> dict:
    prefix = symbol_prefix(qp.name, qp.horizon)
    return make_manifest(
        qp, settings, prefix=prefix, module=extension_module_name(prefix),
        precision="float" if use_float else "double",
        parameters=choose_parameters(qp.p_depends_on_theta, settings.osqp_settings(), parameters),
        config_hash=config_hash_, osqp_version=osqp_version(), templates_hash=templates_hash())


def is_up_to_date(folder: Path, wanted: dict) -> bool:
    """The folder holds this very solver, built, every built file as its manifest records
    (its config hash may differ: see _prepare)."""
    found = read_manifest(folder)
    return is_current(found, wanted, ignore=_NOT_COMPARED) and _build_intact(folder, found)


def _build_intact(folder: Path, found: dict | None) -> bool:
    """The manifest records the built files and each has that size and SHA-256."""
    return found is not None and not artifact_problems(folder, found.get("artifacts"))


def write_sources(qp, settings, folder: Path, *, use_float: bool = False,
                  parameters: str = "auto") -> int:
    """Stages 2–6: every source of ``folder`` (staged, then synced). Returns #files changed."""
    folder = Path(folder)
    prefix = symbol_prefix(qp.name, qp.horizon)
    settings_kwargs = settings.osqp_settings()
    parameters = choose_parameters(qp.p_depends_on_theta, settings_kwargs, parameters)
    with tempfile.TemporaryDirectory(prefix="dmpc_codegen_") as tmp:
        staging = Path(tmp) / folder.name
        # Generate OSQP: workspace set up at the nominal θ (as the interpreted backend is).
        data = qp.evaluate(qp.nominal_theta())
        P = qp.P.copy()
        if data.Px is not None:
            P = sp.csc_matrix((data.Px.copy(), qp.P.indices, qp.P.indptr), shape=qp.P.shape)
        generate_osqp(staging, P, data.q.copy(), qp.A, data.l.copy(), data.u.copy(),
                      settings_kwargs, prefix, parameters, use_float)
        # Generate the CasADi data map θ ↦ (q, l, u [, Px]).
        casadi_sources = generate_data_map(staging, qp.data_function, prefix,
                                           qp.p_depends_on_theta, use_float)
        # Wrapper (C API, C test, Python extension) and CMake, from templates.
        context = solver_context(qp, prefix, extension_module_name(prefix), casadi_sources,
                                 osqp_version(), ca.__version__, use_float, parameters)
        write_wrapper(staging, context)
        write_solver_cmake(staging, context)
        return len(sync_tree(staging, folder))


def compile_solver(folder: Path, *, jobs: int = 1, cancel: BuildCancel | None = None) -> float:
    """Stage 7: CMake configure + build of the static library, C test and extension."""
    return build_stage.cmake_build(folder, jobs=jobs, python=True, cancel=cancel).seconds


def generate_solver(qp, settings, out_dir: Path | None = None, *, use_float: bool = False,
                    parameters: str = "auto", force: bool = False, jobs: int = 1,
                    config_hash_: str | None = None,
                    report: Report = lambda line: None) -> SolverBuild:
    """Generate, compile and record one solver in ``out_dir/<problem>_N<N>/``."""
    with owned_output_dir(Path(out_dir or default_out_dir())) as out:
        job = _prepare(qp, settings, out, use_float, parameters, force, config_hash_)
        if not job.skipped:
            _finish(job, jobs)
    report(_describe(job))
    return job


def _prepare(qp, settings, out_dir: Path, use_float: bool, parameters: str, force: bool,
             config_hash_: str | None) -> SolverBuild:
    # Set up the folder; skip it when its manifest is what we would write now.
    folder = out_dir / folder_name(qp.name, qp.horizon)
    wanted = wanted_manifest(qp, settings, use_float=use_float, parameters=parameters,
                             config_hash_=config_hash_)
    job = SolverBuild(qp.name, int(qp.horizon), folder, wanted, skipped=False)
    found = None if force else read_manifest(folder)
    intact = _build_intact(folder, found)
    if intact and is_current(found, wanted, ignore=_NOT_COMPARED):
        # Same QP, settings and templates. A config change elsewhere (another problem's
        # weights, say) only changes the recorded config hash: update it, skip the rest.
        job.manifest = {**wanted, "artifacts": found["artifacts"],
                        **({"targets": found["targets"]} if "targets" in found else {})}
        if job.manifest != found:
            write_manifest(folder, job.manifest)
        job.skipped = True
        return job
    # No manifest while the folder is being rewritten: an interrupted or failed run leaves
    # a folder that the compiled backend refuses.
    remove_file(folder / MANIFEST)
    if not intact:
        # --force, or built files that are damaged or unaccounted for: CMake would see a
        # truncated file as newer than its sources and keep it, so rebuild from clean.
        clean_builds(folder)
    start = time.perf_counter()
    job.changed_files = write_sources(qp, settings, folder, use_float=use_float,
                                      parameters=wanted["osqp_parameters"])
    job.generate_s = time.perf_counter() - start
    return job


def _finish(job: SolverBuild, jobs: int, cancel: BuildCancel | None = None) -> None:
    job.build_s = compile_solver(job.folder, jobs=jobs, cancel=cancel)
    extension = build_stage.extension_path(job.folder, job.manifest["python_module"])
    built = host_artifacts(job.folder, job.manifest, extension)
    job.manifest = {**job.manifest, "artifacts": record_artifacts(job.folder, built)}
    write_manifest(job.folder, job.manifest)


def _describe(job: SolverBuild) -> str:
    name = job.folder.name
    if job.skipped:
        text = f"{name}: up to date (manifest unchanged), skipped; use --force to regenerate"
    else:
        text = (f"{name}: generated {job.source_files} files, {job.source_bytes / 1e3:.0f} kB "
                f"in {job.generate_s:.2f} s, compiled in {job.build_s:.1f} s")
    for triplet, seconds in job.cross_s.items():
        text += (f"; {triplet}: up to date" if seconds is None
                 else f"; {triplet}: cross-compiled in {seconds:.1f} s")
    return text


def _cross_build(job: SolverBuild, triplet: str, jobs: int,
                 cancel: BuildCancel | None = None) -> None:
    """Stage 7b: static library + C test program for ``triplet`` in ``build-<triplet>/``,
    recorded under the manifest's ``targets``; kept when the sources and it are unchanged."""
    recorded = (job.manifest.get("targets") or {}).get(triplet) or {}
    if job.skipped and not artifact_problems(job.folder, recorded.get("artifacts")):
        job.cross_s[triplet] = None
        return
    directory = cross.build_dir(job.folder, triplet)
    clean_dir(directory)  # always from clean: the toolchain or the sources changed
    toolchain = cross.write_toolchain(directory, triplet)
    result = build_stage.cmake_build(job.folder, directory, jobs=jobs, python=False,
                                     defines={"CMAKE_TOOLCHAIN_FILE": str(toolchain)},
                                     cancel=cancel)
    api = job.manifest["c_api"]
    built = [directory / f"lib{api['library']}.a", directory / api["test_program"]]
    targets = {**(job.manifest.get("targets") or {}),
               triplet: {"artifacts": record_artifacts(job.folder, built)}}
    job.manifest = {**job.manifest, "targets": dict(sorted(targets.items()))}
    job.cross_s[triplet] = result.seconds
    write_manifest(job.folder, job.manifest)


# ── several solvers ─────────────────────────────────────────────────────────────────────

def generate_solvers(config: Config, requests: Iterable[tuple[str, int]],
                     out_dir: Path | None = None, *, use_float: bool = False,
                     parameters: str = "auto", force: bool = False, jobs: int = 1,
                     c_test: bool = True, targets: Iterable[str] = (),
                     report: Report = lambda line: None) -> list[SolverBuild]:
    """Run the pipeline for each (problem, horizon); compile up to ``jobs`` in parallel.

    ``targets``: GNU triplets (see :mod:`.cross`) to cross-compile each folder's static
    library and C test program for, besides the host build.

    ``report`` receives one progress line per event.  With ``c_test`` and at least two
    solvers in ``out_dir``, they are linked into one C program, which is built and run.
    ``out_dir`` must be owned by generate and is locked meanwhile (see :mod:`.ownership`).
    On KeyboardInterrupt the running builds are stopped and the queued ones dropped.
    """
    requests = list(dict.fromkeys((name, int(horizon)) for name, horizon in requests))
    if not requests:
        raise ProblemError("generate: no solvers requested (empty problem list)")
    targets = tuple(dict.fromkeys(targets))
    for triplet in targets:
        cross.cross_compiler(triplet)  # a missing cross compiler fails before any work
    with owned_output_dir(Path(out_dir or default_out_dir())) as out:
        options = dict(use_float=use_float, parameters=parameters, force=force,
                       targets=targets)
        results = _generate_all(config, requests, out, options, int(jobs), report)
        if c_test:
            multi_solver_test(out, jobs=jobs, report=report)
    return results


def _generate_all(config: Config, requests: list[tuple[str, int]], out_dir: Path,
                  options: dict, jobs: int, report: Report) -> list[SolverBuild]:
    total = len(requests)
    concurrency = max(1, min(jobs, total))
    per_build = max(1, jobs // concurrency)
    chash = config_hash(config)
    lock = threading.Lock()
    done = [0]
    cancel = BuildCancel()
    results: list[SolverBuild] = []

    def finished(job: SolverBuild) -> None:
        with lock:
            done[0] += 1
            report(f"[{done[0]}/{total}] {_describe(job)}")

    def compile_job(job: SolverBuild) -> SolverBuild:
        if not job.skipped:
            _finish(job, per_build, cancel)
        for triplet in options["targets"]:
            _cross_build(job, triplet, per_build, cancel)
        finished(job)
        return job

    futures: list[Future] = []
    with ThreadPoolExecutor(max_workers=concurrency) as pool:
        try:
            for name, horizon in requests:
                qp = build_problem(name, config, horizon)                   # build problem
                job = _prepare(qp, config.solver.for_problem(name), out_dir, options["use_float"],
                               options["parameters"], options["force"], chash)
                results.append(job)
                if job.skipped and not options["targets"]:
                    finished(job)
                    continue
                if not job.skipped:
                    with lock:
                        report(f"      {job.folder.name}: sources ready "
                               f"({job.generate_s:.2f} s), compiling...")
                futures.append(pool.submit(compile_job, job))
            wait(futures)
        except BaseException:
            # Ctrl-C (or a failed problem): queued builds never start, running ones stop.
            for future in futures:
                future.cancel()
            cancel.cancel()
            raise
    _raise_build_errors([f.exception() for f in futures if f.exception() is not None])
    return results


def _raise_build_errors(errors: list[BaseException]) -> None:
    if not errors:
        return
    if len(errors) == 1 or not all(isinstance(e, CodegenError) for e in errors):
        raise errors[0]
    raise CodegenError(f"{len(errors)} solver builds failed:\n"
                       + "\n".join(str(e) for e in errors),
                       output="\n".join(getattr(e, "output", "") for e in errors))
