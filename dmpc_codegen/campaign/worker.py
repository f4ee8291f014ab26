"""One campaign run inside a worker: draw ──► config ──► simulate() ──► a flat record.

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
from .solvers import SolverPlace, check_solvers
from .store import compared_columns, drawn_columns, flatten


def resolved_config_hash(config: Config) -> str:
    """SHA-256 of the full resolved config of a run (every key, not only the QP's)."""
    return hashlib.sha256(json.dumps(config.to_dict(), sort_keys=True).encode()).hexdigest()


def run_one(base: Config, task: RunTask, backend: str = "python",
            solvers: SolverPlace | None = None) -> dict:
    """The record of one landing; a run that raises is recorded with its error text.

    ``solvers``: where a generated backend (``compiled``) finds the run's solver set."""
    start = time.perf_counter()
    record = {"run_id": task.run_id, "algorithm": task.algorithm, "draw": task.draw.index,
              "seed": task.draw.seed, "version": __version__, "error": None,
              "config_hash": None, **compared_columns(task), **drawn_columns(task)}
    try:
        with threadpool_limits(1):
            config = config_for(base, task)
            record["config_hash"] = resolved_config_hash(config)
            folder = solvers and check_solvers(solvers, config, task.algorithm)
            summary = simulate(config, task.algorithm, backend, folder).summary
        summary = {k: v for k, v in summary.items() if k not in ("algorithm", "seed")}
        record.update(flatten(summary))
    except Exception as exc:
        record["error"] = f"{type(exc).__name__}: {exc}".splitlines()[0]
    record["wall_time_s"] = time.perf_counter() - start
    return record
