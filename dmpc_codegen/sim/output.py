"""The run directory: summary.json, timeseries.csv, the resolved config and the plots.

Written atomically: everything goes into a temporary sibling directory that replaces the
run directory only once complete, so a full disk or an interrupt leaves the previous run
(or nothing), never a summary beside a cut CSV or the previous run's plots beside new data.
A directory is only replaced when it is empty or a run directory (it holds
:data:`MARKER`, or only files a run writes); anything else is refused.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

from ..config import Config
from ..errors import DmpcError
from ..plans import write_plans
from ..record.columns import ROW_NAMES, unknown_columns
from ..record.summary import RunSummary
from .run_reader import CONFIG, SUMMARY, TIMESERIES, read_run

MARKER = ".dmpc-run"
"""Marks a directory written by :func:`write_run` (so it may be replaced)."""
RUN_SUFFIXES = (".json", ".csv", ".yaml", ".png", ".mcap", ".npz")
"""Files of these kinds in a directory without :data:`MARKER` count as an older run's."""

__all__ = ["write_run", "check_run_dir", "read_run", "write_timeseries", "SUMMARY", "TIMESERIES",
           "CONFIG"]


class RunDirectoryError(DmpcError):
    """The run directory cannot be written (it holds files that are not a run's)."""


def write_run(run_dir: str | Path, config: Config, rows: list[dict], summary: RunSummary,
              plots: bool = True, plans=None) -> Path:
    """Write everything a run produced, atomically; returns the directory. ``plans``: the
    agents' plans ({role: PlanSeries}, written as plans.npz)."""
    run_dir = check_run_dir(run_dir)
    staging = Path(tempfile.mkdtemp(prefix=f".{run_dir.name}.tmp-", dir=run_dir.parent))
    try:
        _write_files(staging, config, rows, summary, plots)
        if plans:
            write_plans(staging, plans)
        _replace(staging, run_dir)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return run_dir


def _write_files(folder: Path, config: Config, rows: list[dict], summary: RunSummary,
                 plots: bool) -> None:
    import yaml

    data = summary.to_dict()
    _reject_non_finite(data, SUMMARY)
    _write_synced(folder / SUMMARY, json.dumps(data, indent=2, allow_nan=False) + "\n")
    _write_synced(folder / CONFIG, yaml.safe_dump(config.to_dict(), sort_keys=False))
    write_timeseries(folder / TIMESERIES, rows)
    if plots:
        from .plots import plot_run  # matplotlib only when plotting
        plot_run(folder, config, rows, summary)
    _write_synced(folder / MARKER, "written by dmpc-codegen; this directory may be replaced\n")


def _write_synced(path: Path, text: str) -> None:
    with path.open("w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())


def _reject_non_finite(value, where: str) -> None:
    """A NaN or infinity in summary.json is a bug upstream: say where, do not write it."""
    if isinstance(value, float) and not math.isfinite(value):
        raise DmpcError(f"{where}: {value} is not a number JSON can hold")
    if isinstance(value, dict):
        for key, item in value.items():
            _reject_non_finite(item, f"{where}: {key}")
    elif isinstance(value, (list, tuple)):
        for item in value:
            _reject_non_finite(item, where)


def check_run_dir(run_dir: str | Path) -> Path:
    """Fail now if ``run_dir`` cannot be written later: not replaceable, or its parent cannot
    be created. Returns it as a Path."""
    run_dir = Path(run_dir)
    _check_replaceable(run_dir)
    run_dir.absolute().parent.mkdir(parents=True, exist_ok=True)
    return run_dir


def _check_replaceable(run_dir: Path) -> None:
    if not run_dir.exists():
        return
    if not run_dir.is_dir():
        raise RunDirectoryError(f"{run_dir}: exists and is not a directory")
    entries = [p for p in run_dir.iterdir() if p.name != MARKER]
    if not entries:
        return
    # Even a marked run directory is refused when it holds a file a run does not write
    # (replacing it would delete the user's file).
    foreign = [p.name for p in entries if not (p.is_file() and p.suffix in RUN_SUFFIXES)]
    if not foreign and (run_dir / MARKER).is_file():
        return
    if foreign or not (run_dir / SUMMARY).is_file():
        name = foreign[0] if foreign else entries[0].name
        raise RunDirectoryError(f"{run_dir}: not a run directory (holds {name}); "
                                "choose another --out or empty it")


def _replace(staging: Path, run_dir: Path) -> None:
    """Swap the finished staging directory in; the old run is removed only after."""
    if not run_dir.exists():
        os.replace(staging, run_dir)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{run_dir.name}.old-", dir=run_dir.parent))
    os.replace(run_dir, old / run_dir.name)
    try:
        os.replace(staging, run_dir)
    except BaseException:
        os.replace(old / run_dir.name, run_dir)
        old.rmdir()
        raise
    shutil.rmtree(old, ignore_errors=True)


def write_timeseries(path: Path, rows: list[dict]) -> None:
    """timeseries.csv: the declared columns the rows carry, in schema order."""
    unknown = unknown_columns(rows)
    if unknown:
        raise ValueError(f"row columns not declared in record.columns: {unknown}")
    present = {key for row in rows for key in row}
    columns = [name for name in ROW_NAMES if name in present]
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, columns, restval="")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(v) for k, v in row.items()})
        f.flush()
        os.fsync(f.fileno())


def _cell(value):
    return f"{value:.9g}" if isinstance(value, float) else value
