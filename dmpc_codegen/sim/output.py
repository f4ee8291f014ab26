"""The run directory: summary.json, timeseries.csv, the resolved config and the plots."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import yaml

from ..config import Config, config_from_dict
from ..errors import DmpcError

SUMMARY, TIMESERIES, CONFIG = "summary.json", "timeseries.csv", "config.yaml"


def write_run(run_dir: str | Path, config: Config, rows: list[dict], summary: dict,
              plots: bool = True) -> Path:
    """Write everything a run produced; returns the directory."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / SUMMARY).write_text(json.dumps(summary, indent=2) + "\n")
    (run_dir / CONFIG).write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))
    write_timeseries(run_dir / TIMESERIES, rows)
    if plots:
        from .plots import plot_run  # noqa: PLC0415 (matplotlib only when plotting)
        plot_run(run_dir, config, rows, summary)
    return run_dir


def write_timeseries(path: Path, rows: list[dict]) -> None:
    columns = list(dict.fromkeys(key for row in rows for key in row))
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, columns, restval="")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(v) for k, v in row.items()})


def _cell(value):
    return f"{value:.9g}" if isinstance(value, float) else value


def read_run(run_dir: str | Path) -> tuple[Config, list[dict], dict]:
    """(config, rows, summary) of a run directory written by :func:`write_run`."""
    run_dir = Path(run_dir)
    for name in (SUMMARY, TIMESERIES, CONFIG):
        if not (run_dir / name).is_file():
            raise DmpcError(f"{run_dir}: not a run directory (no {name})")
    config = config_from_dict(yaml.safe_load((run_dir / CONFIG).read_text()))
    with (run_dir / TIMESERIES).open() as f:
        rows = [{k: _number(v) for k, v in row.items()} for row in csv.DictReader(f)]
    return config, rows, json.loads((run_dir / SUMMARY).read_text())


def _number(text: str):
    if text == "":
        return math.nan
    try:
        value = float(text)
    except ValueError:
        return text
    return int(value) if value.is_integer() and "." not in text and "e" not in text else value
