"""Reading a run directory back (``dmpc-codegen plot``), with a one-line error for damage.

Every file is checked before use: a truncated, empty or binary timeseries.csv, a summary.json
or config.yaml that does not parse or does not match its schema each raise
:class:`RunReadError` naming the file (and the line or key).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from ..config import Config, config_from_dict
from ..errors import DmpcError
from ..record.columns import COLUMNS
from ..record.summary import RunSummary

SUMMARY, TIMESERIES, CONFIG = "summary.json", "timeseries.csv", "config.yaml"
PLOT_COLUMNS = ("t", "uav_x", "uav_y", "uav_h", "usv_x", "usv_y", "d", "h_min")
"""Columns the plots draw: a time series without them cannot be plotted."""


class RunReadError(DmpcError):
    """A run directory's file is missing, damaged or does not match its schema."""


def read_run(run_dir: str | Path) -> tuple[Config, list[dict], RunSummary]:
    """(config, rows, summary) of a run directory written by ``write_run``."""
    run_dir = Path(run_dir)
    for name in (SUMMARY, TIMESERIES, CONFIG):
        if not (run_dir / name).is_file():
            raise RunReadError(f"{run_dir}: not a run directory (no {name})")
    config, rows = read_config(run_dir / CONFIG), read_timeseries(run_dir / TIMESERIES)
    summary = read_summary(run_dir / SUMMARY)
    if len(rows) != summary.steps + 1:  # cut at a line boundary: every line looks whole
        raise RunReadError(f"{run_dir / TIMESERIES}: truncated ({len(rows)} rows, "
                           f"{SUMMARY} says {summary.steps} steps + the final state)")
    return config, rows, summary


def _text(path: Path) -> str:
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise RunReadError(f"{path}: not a text file") from None
    if "\0" in text:
        raise RunReadError(f"{path}: not a text file (NUL bytes)")
    return text


def read_config(path: Path) -> Config:
    import yaml

    try:
        data = yaml.safe_load(_text(path))
    except yaml.YAMLError as exc:
        raise RunReadError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise RunReadError(f"{path}: expected a mapping of config keys")
    try:
        return config_from_dict(data)
    except DmpcError as exc:
        raise RunReadError(f"{path}: {exc}") from None


def read_summary(path: Path) -> RunSummary:
    try:
        data = json.loads(_text(path))
    except json.JSONDecodeError as exc:
        raise RunReadError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    try:
        return RunSummary.from_dict(data, str(path))
    except TypeError as exc:
        raise RunReadError(f"{path}: {exc}") from None


def read_timeseries(path: Path) -> list[dict]:
    """Rows of timeseries.csv as numbers; every line must have every column."""
    text = _text(path)
    if not text:
        raise RunReadError(f"{path}: empty (no header)")
    if not text.endswith("\n"):
        raise RunReadError(f"{path}: truncated (the last line is incomplete)")
    lines = text.splitlines()
    reader = csv.reader(lines)
    header = next(reader)
    unknown = [name for name in header if name not in COLUMNS]
    if unknown:
        raise RunReadError(f"{path}: unknown column {unknown[0]!r}")
    missing = [name for name in PLOT_COLUMNS if name not in header]
    if missing:
        raise RunReadError(f"{path}: no column {missing[0]!r}")
    rows = []
    for number, cells in enumerate(reader, 2):
        if len(cells) != len(header):
            raise RunReadError(f"{path}:{number}: {len(cells)} of {len(header)} columns "
                               "(truncated?)")
        rows.append({name: _number(text, path, number, name) for name, text in zip(header, cells)})
    if not rows:
        raise RunReadError(f"{path}: no rows")
    return rows


def _number(text: str, path: Path, line: int, column: str):
    if text == "":
        return math.nan
    try:
        value = float(text)
    except ValueError:
        raise RunReadError(f"{path}:{line}: {column}: not a number ({text[:20]!r})") from None
    return int(value) if value.is_integer() and "." not in text and "e" not in text else value
