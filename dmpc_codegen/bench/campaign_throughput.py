"""``bench campaign``: landings per minute of one campaign on each executor, side by side.

The same first ``runs`` landings of a spec run serially, on the process pool with 1 and 2
workers, and on a 2-worker ``distributed.LocalCluster`` (when dask is installed). Start-up of
the pool or cluster is inside the timing: it is what a user waits for.
"""

from __future__ import annotations

import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from collections.abc import Callable, Iterator

from ..campaign import runner

COLUMNS = ("executor", "workers", "runs", "wall (s)", "landings / min", "per-worker efficiency")


@contextmanager
def _local_cluster(workers: int) -> Iterator:
    # dask.distributed is an optional extra (`pip install -e '.[cluster]'`).
    from distributed import LocalCluster
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        with runner.dask_executor(cluster.scheduler_address) as executor:
            yield executor


def _executors() -> list[tuple[str, int, Callable]]:
    modes = [("serial", 1, lambda: runner.local_pool(0)),
             ("process pool", 1, lambda: runner.local_pool(1)),
             ("process pool", 2, lambda: runner.local_pool(2))]
    try:
        import distributed  # noqa: F401
        modes.append(("dask LocalCluster", 2, lambda: _local_cluster(2)))
    except ImportError:
        pass
    return modes


def throughput_rows(spec_path: str | Path, runs: int,
                    progress: Callable[[], None] = lambda: None) -> list[dict]:
    """One row per executor: wall time of the same ``runs`` landings and the rate."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, (name, workers, make) in enumerate(_executors()):
            campaign = runner.prepare(spec_path, Path(tmp) / str(i), limit=runs)
            start = time.perf_counter()
            with make() as executor:
                runner.run(campaign, executor)
            wall = time.perf_counter() - start
            rows.append({"executor": name, "workers": workers, "runs": len(campaign.tasks),
                         "wall_s": wall, "per_min": 60 * len(campaign.tasks) / wall})
            progress()
    serial = rows[0]["per_min"]
    for row in rows:
        row["efficiency"] = row["per_min"] / row["workers"] / serial
    return rows


def format_markdown(rows: list[dict]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['executor']} | {r['workers']} | {r['runs']} | {r['wall_s']:.1f} | "
                     f"{r['per_min']:.1f} | {r['efficiency']:.2f} |")
    return "\n".join(lines)
