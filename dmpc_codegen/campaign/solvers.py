"""Generated solvers of a campaign (``--backend compiled``): one solver set per QP config hash.

Runs whose QP-defining config sections agree (:func:`~dmpc_codegen.config.config_hash`, the
hash every generated manifest records) fly the same QPs, so they share one folder
``ROOT/<hash>/`` holding a ``<problem>_N<N>/`` solver for every (problem, N) any of them needs
(``agents.required_solvers``). Each set is generated once, before any run starts; every run
then checks, on its worker, that its set is there, and is recorded with a one-line error that
says how to get it there when it is not.
"""

from __future__ import annotations

import socket
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from ..agents import required_solvers
from ..codegen.build import extension_path
from ..codegen.folder import folder_name
from ..codegen.manifest import read_manifest
from ..config import Config, config_hash
from ..errors import DmpcError
from .draws import RunTask, config_for

SOLVERS_DIR = "solvers"
"""Default solver root inside the campaign folder: ``OUT/solvers/<hash>/``."""
HASH_CHARS = 16
"""Leading hex digits of the config hash that name a set's folder."""


class MissingSolversError(DmpcError):
    """A run's generated solvers are not on the worker that was given it."""


@dataclass
class SolverSet:
    """The solvers of every run whose QPs share one config hash."""

    hash: str
    """First HASH_CHARS hex digits of ``config_hash`` (the folder name)."""
    config: Config
    """One of the runs' configs (they agree on every QP-defining key)."""
    solvers: set[tuple[str, int]] = field(default_factory=set)
    """(problem, N) pairs any of the runs builds."""
    runs: int = 0


@dataclass(frozen=True)
class SolverPlace:
    """Where the workers find the solver sets, and what to tell them when a set is missing."""

    root: str
    """Absolute folder holding one ``<hash>/`` folder per set (the same path on every worker)."""
    how_to_get_them: str
    """The advice in a missing-solvers error (a shared path, or the command that makes them)."""

    def folder(self, config: Config) -> Path:
        return Path(self.root) / solver_hash(config)


def solver_hash(config: Config) -> str:
    return config_hash(config)[:HASH_CHARS]


def solver_sets(base: Config, tasks: Iterable[RunTask]) -> list[SolverSet]:
    """The distinct solver sets of ``tasks``, in the order their first run appears."""
    sets: dict[str, SolverSet] = {}
    for task in tasks:
        config = config_for(base, task)
        key = solver_hash(config)
        chosen = sets.setdefault(key, SolverSet(key, config))
        chosen.solvers.update(required_solvers(task.algorithm, config))
        chosen.runs += 1
    return list(sets.values())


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
            f"(config hash {folder.name}): {place.how_to_get_them}")
    return folder
