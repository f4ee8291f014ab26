"""One campaign run inside a worker: draw ──► config ──► simulate() ──► a :class:`~.record.RunRecord`.

Everything the worker needs arrives pickled (the base config and the task); solvers are built
here, in the worker, because CasADi and OSQP objects do not pickle.
"""

from __future__ import annotations

import hashlib
import json
import time

from threadpoolctl import threadpool_limits

from .. import __version__
from ..config import Config
from ..sim.simulator import simulate
from .draws import RunTask, config_for
from .record import RunRecord
from .solvers import SolverPlace, check_solvers
from .store import compared_columns, drawn_columns, flatten


def resolved_config_hash(config: Config) -> str:
    """SHA-256 of the full resolved config of a run (every key, not only the QP's)."""
    return hashlib.sha256(json.dumps(config.to_dict(), sort_keys=True).encode()).hexdigest()


def run_one(base: Config, task: RunTask, backend: str = "python",
            solvers: SolverPlace | None = None) -> RunRecord:
    """The record of one landing; a run that raises is recorded with its error text.

    ``solvers``: where a generated backend (``compiled``) finds the run's solver set."""
    start = time.perf_counter()
    config_hash, error, metrics = None, None, {}
    try:
        with threadpool_limits(1):
            config = config_for(base, task)
            config_hash = resolved_config_hash(config)
            folder = solvers and check_solvers(solvers, config, task.algorithm)
            summary = simulate(config, task.algorithm, backend, folder).summary
        metrics = flatten({k: v for k, v in summary.items() if k not in ("algorithm", "seed")})
    except Exception as exc:
        error = f"{type(exc).__name__}: {exc}".splitlines()[0]
    return RunRecord(task.run_id, task.algorithm, task.draw.index, task.draw.seed, __version__,
                     config_hash, error, time.perf_counter() - start, compared_columns(task),
                     drawn_columns(task), metrics)
