"""Generated solvers of a campaign (``--backend compiled``): one solver set per distinct QP set.

Runs whose QPs are the same share one folder ``ROOT/<key>/`` holding a ``<problem>_N<N>/``
solver for every (problem, N) any of them needs (``agents.required_solvers``). "The same" is
what the compiled backend checks before loading a solver: the ``qp_fingerprint`` of every
problem the spec's algorithms build, and the solver settings. So a varied key that only enters
θ (``usv.desired_velocity``, say) changes the config hash but not the set; a horizon or a cost
weight compiled into P makes another set. The QPs are built (not compiled) once per distinct
:func:`~dmpc_codegen.config.config_hash` and horizons (:func:`solver_request`) to find the key.
The parent maps each request to its set (:class:`SolverPlace`); every run then checks, on its
worker, that its set is there, and is recorded with a one-line error that says how to get it
there when it is not.
"""

from __future__ import annotations

import hashlib
import json
import socket
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from ..agents import required_solvers
from ..codegen.build import available_cores, extension_path
from ..codegen.folder import folder_name
from ..codegen.manifest import qp_fingerprint, read_manifest, solver_settings
from ..config import Config, config_hash
from ..errors import DmpcError
from ..problems import build_problem
from .draws import RunTask, config_for

SOLVERS_DIR = "solvers"
"""Default solver root inside the campaign folder: ``OUT/solvers/<key>/``."""
HASH_CHARS = 16
"""Leading hex digits of a set's key (:func:`set_key`) that name its folder."""


class MissingSolversError(DmpcError):
    """A run's generated solvers are not on the worker that was given it."""


@dataclass
class SolverSet:
    """The solvers of every run whose QPs are the same (one :func:`set_key`)."""

    hash: str
    """First HASH_CHARS hex digits of the set's key (the folder name)."""
    config: Config
    """One of the runs' configs (they all build the same QPs; it is what generate gets)."""
    solvers: set[tuple[str, int]] = field(default_factory=set)
    """(problem, N) pairs any of the runs builds."""
    runs: int = 0
    config_hashes: set[str] = field(default_factory=set)
    """Full ``config_hash`` of every run in the set."""
    requests: set[str] = field(default_factory=set)
    """:func:`solver_request` of every run in the set (a worker's way to its folder)."""


@dataclass(frozen=True)
class SolverPlace:
    """Where the workers find the solver sets, and what to tell them when a set is missing."""

    root: str
    """Absolute folder holding one ``<hash>/`` folder per set (the same path on every worker)."""
    how_to_get_them: str
    """The advice in a missing-solvers error (a shared path, or the command that makes them)."""
    algorithms: tuple[str, ...] = ()
    """The spec's algorithms (what :func:`solver_request` is over)."""
    sets: dict[str, str] = field(default_factory=dict)
    """Set folder name of each :func:`solver_request` (computed in the parent: the QPs are
    built there once per request, not on every worker)."""

    def folder(self, config: Config) -> Path:
        request = solver_request(config, self.algorithms)[0]
        if request not in self.sets:
            raise MissingSolversError(f"no solver set was planned for config hash "
                                      f"{config_hash(config)[:HASH_CHARS]} in {self.root}: "
                                      f"{self.how_to_get_them}")
        return Path(self.root) / self.sets[request]


def solver_request(config: Config, algorithms: Iterable[str]) -> tuple[str, list[tuple[str, int]]]:
    """(SHA-256 of the config hash and the pairs, the pairs): the (problem, N) pairs that
    ``algorithms`` build from ``config``. Cheap; equal requests have equal sets."""
    pairs = sorted({pair for algorithm in algorithms
                    for pair in required_solvers(algorithm, config)})
    data = json.dumps([config_hash(config), pairs]).encode()
    return hashlib.sha256(data).hexdigest(), pairs


def set_key(config: Config, pairs: Iterable[tuple[str, int]]) -> str:
    """SHA-256 of what the generated solvers of ``config`` are: every (problem, N) of
    ``pairs`` with its ``qp_fingerprint``, and the solver settings.

    ``pairs``: what all the spec's algorithms build, not a run's own, so that a run's set
    does not depend on which other runs are pending (``--resume``, ``--limit``, replay find
    the same folder)."""
    data = {"solver_settings": solver_settings(config.solver),
            "qps": [[problem, horizon, qp_fingerprint(build_problem(problem, config, horizon))]
                    for problem, horizon in pairs]}
    per_problem = {p: solver_settings(config.solver.for_problem(p)) for p, _ in pairs
                   if config.solver.problems.overrides(p)}
    if per_problem:  # only then: the keys of sets without per-problem settings stay as they were
        data["problem_solver_settings"] = per_problem
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def solver_sets(base: Config, tasks: Iterable[RunTask],
                algorithms: Iterable[str]) -> list[SolverSet]:
    """The distinct solver sets of ``tasks`` (``algorithms``: the spec's), in the order their
    first run appears; the QPs are built once per distinct :func:`solver_request`."""
    algorithms = tuple(algorithms)
    keys: dict[str, str] = {}
    sets: dict[str, SolverSet] = {}
    for task in tasks:
        config = config_for(base, task)
        request, pairs = solver_request(config, algorithms)
        if request not in keys:
            keys[request] = set_key(config, pairs)[:HASH_CHARS]
        chosen = sets.setdefault(keys[request], SolverSet(keys[request], config))
        chosen.solvers.update(required_solvers(task.algorithm, config))
        chosen.runs += 1
        chosen.config_hashes.add(config_hash(config))
        chosen.requests.add(request)
    return list(sets.values())


def set_folders(sets: Iterable[SolverSet]) -> dict[str, str]:
    """:func:`solver_request` ──► set folder name, the mapping a :class:`SolverPlace` carries."""
    return {request: chosen.hash for chosen in sets for request in chosen.requests}


def compile_jobs(workers: int | None = None, cores: int | None = None) -> int:
    """Compiles at a time before a campaign's flights. They run on this host (its local
    workers, if any, wait meanwhile; a Dask cluster's are elsewhere), so at most its
    ``cores``; at most the ``workers`` asked for (``--workers 1``: one core's worth of this
    host); 1 for a serial run (0); None (not given): all its cores."""
    cores = available_cores() if cores is None else cores
    return max(1, min(cores, cores if workers is None else workers))


def generate_sets(sets: list[SolverSet], root: str | Path, jobs: int = 1,
                  report: Callable[[str], None] = lambda line: None) -> None:
    """Generate (or find up to date) every set under ``root``, compiling ``jobs`` at a time."""
    from ..codegen.pipeline import generate_solvers  # CMake and CasADi codegen: only here

    for i, chosen in enumerate(sets, 1):
        report(f"solver set {i}/{len(sets)} ({chosen.hash}, {chosen.runs} runs): "
               + ", ".join(folder_name(p, n) for p, n in sorted(chosen.solvers)))
        generate_solvers(chosen.config, sorted(chosen.solvers), Path(root) / chosen.hash,
                         jobs=jobs, c_test=False, report=lambda line: report(f"  {line}"))


def missing_solvers(folder: Path, solvers: Iterable[tuple[str, int]]) -> list[str]:
    """Names of the ``<problem>_N<N>`` solvers of ``folder`` without a manifest or extension.

    A solver that is there but stale or damaged is refused later, by the compiled backend's
    own manifest and artifact checks (with the regenerate command)."""
    missing = []
    for problem, horizon in solvers:
        solver = Path(folder) / folder_name(problem, horizon)
        manifest = read_manifest(solver)
        if manifest is None or not extension_path(solver, manifest["python_module"]).is_file():
            missing.append(solver.name)
    return missing


def check_solvers(place: SolverPlace, config: Config, algorithm: str) -> Path:
    """The folder of this run's solver set; :class:`MissingSolversError` when it is incomplete."""
    folder = place.folder(config)
    missing = missing_solvers(folder, required_solvers(algorithm, config))
    if missing:
        raise MissingSolversError(
            f"worker {socket.gethostname()} has no compiled {', '.join(missing)} in {folder} "
            f"(solver set {folder.name}, config hash {config_hash(config)[:HASH_CHARS]}): "
            f"{place.how_to_get_them}")
    return folder
