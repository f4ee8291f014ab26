"""Campaign results: one fsync'd JSON file per finished run, compacted into one Parquet table.

The JSON files are the journal (a SIGKILL loses at most the runs in flight); ``results.parquet``
is rewritten atomically from them, with the schema :func:`table_schema` declares.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from collections.abc import Callable, Iterable

import pyarrow as pa
import pyarrow.parquet as pq

from .draws import RunTask, compared_cell
from .record import DamagedRecord, RecordLayout, RunRecord
from .spec import CampaignSpec, Choice, Grid, Polar, SpecError, Uniform

RUNS_DIR, RESULTS = "runs", "results.parquet"

FIXED = [("run_id", pa.string()), ("algorithm", pa.string()), ("draw", pa.int64()),
         ("seed", pa.uint64()), ("config_hash", pa.string()), ("version", pa.string()),
         ("wall_time_s", pa.float64()), ("error", pa.string())]
"""Columns every campaign has, before the drawn values and the summary metrics."""

METRICS = {"backend": pa.string(), "horizon": pa.int64(), "inner_horizon": pa.int64(),
           "outer_period": pa.int64(), "landed": pa.bool_(), "touched_down": pa.bool_(),
           "safety_violation_steps": pa.int64(), "deadline_misses": pa.int64(),
           "outer_budget_misses": pa.int64(), "guard_steps": pa.int64(),
           "qp_failures.uav": pa.int64(), "qp_failures.usv": pa.int64(),
           "messages_sent": pa.int64(), "messages_lost": pa.int64(), "steps": pa.int64(),
           "touchdown_outcome": pa.string()}
"""summary.json metrics that are not floats; every other metric is a float64 column."""

TIMING = ("wall_time_s", "wall_s", "realtime_factor", "deadline_misses", "outer_budget_misses")
"""Columns (and prefixes: ``iteration_ms.*``) that depend on the machine, not the landing."""
TIMING_PREFIXES = ("iteration_ms.", "usv_iteration_ms.")


def is_timing(column: str) -> bool:
    return column in TIMING or column.startswith(TIMING_PREFIXES)


def flatten(summary: dict, prefix: str = "") -> dict[str, Any]:
    """Nested summary dicts become dotted columns (``iteration_ms.median``), lists of numbers
    one column per entry (``disturbance_estimate.uav.final[0]``)."""
    flat: dict[str, Any] = {}
    for key, value in summary.items():
        if not prefix and key == "world":
            continue  # the world's settings are inputs (drawn columns), not metrics
        if isinstance(value, dict):
            flat.update(flatten(value, f"{prefix}{key}."))
        elif _numbers(value):
            flat.update({f"{prefix}{key}[{i}]": v for i, v in enumerate(value)})
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def _numbers(value: Any) -> bool:
    return (isinstance(value, list) and bool(value)
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value))


def drawn_columns(task: RunTask) -> dict[str, Any]:
    """The draw's values as columns: vectors one column per component, other lists as JSON."""
    columns: dict[str, Any] = {}
    for key, value in task.draw.values.items():
        if isinstance(value, list) and all(isinstance(v, (int, float)) for v in value):
            columns.update({f"{key}[{i}]": float(v) for i, v in enumerate(value)})
        elif isinstance(value, (list, dict)):
            columns[key] = json.dumps(value, sort_keys=True)
        else:
            columns[key] = value
    return {**columns, **task.draw.derived}


def compared_columns(task: RunTask) -> dict[str, Any]:
    """The run's compared value in a column named after the compared key."""
    return {key: compared_cell(value) for key, value in task.compared.items()}


def compared_stored(spec: CampaignSpec, value: Any) -> Any:
    """A compared value as the table's column holds it: a number of a mixed ``[null, 35.0]``
    factor is JSON text there (``"35.0"``), so arms are matched on this, not on the value."""
    return _cell(compared_cell(value), compared_schema(spec)[0][1])


def compared_schema(spec: CampaignSpec) -> list[tuple[str, pa.DataType]]:
    """The compared key's column: bool, int, float or string; JSON text for vectors."""
    if not spec.compare:
        return []
    key = spec.compared_key
    fields = _choice_fields(key, spec.compared_values)
    return fields if [name for name, _ in fields] == [key] else [(key, pa.string())]


def drawn_schema(spec: CampaignSpec) -> list[tuple[str, pa.DataType]]:
    fields = []
    for key, dist in spec.vary.items():
        if isinstance(dist, Uniform) and isinstance(dist.uniform[0], list):
            fields += [(f"{key}[{i}]", pa.float64()) for i in range(len(dist.uniform[0]))]
        elif isinstance(dist, (Choice, Grid)):
            fields += _choice_fields(key, dist.choice if isinstance(dist, Choice) else dist.grid)
        elif isinstance(dist, Polar):
            fields += [(name, pa.float64()) for name in
                       (f"{key}[0]", f"{key}[1]", f"{key}.speed", f"{key}.direction_deg")]
        else:
            fields.append((key, pa.float64()))
    return fields


def continuous_columns(spec: CampaignSpec) -> set[str]:
    """Columns drawn from continuous distributions (binned by quantiles in the report)."""
    discrete = {name for key, dist in spec.vary.items() if isinstance(dist, (Choice, Grid))
                for name, _ in drawn_schema(spec) if name == key or name.startswith(f"{key}[")}
    return {name for name, _ in drawn_schema(spec)} - discrete


def _choice_fields(key: str, values: list) -> list[tuple[str, pa.DataType]]:
    if all(isinstance(v, bool) for v in values):
        return [(key, pa.bool_())]
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return [(key, _int_type(values))]
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return [(key, pa.float64())]
    lengths = {len(v) if isinstance(v, list) else None for v in values}
    if len(lengths) == 1 and None not in lengths and all(
            isinstance(x, (int, float)) for v in values for x in v):
        return [(f"{key}[{i}]", pa.float64()) for i in range(lengths.pop())]
    return [(key, pa.string())]  # mixed, nested or null choices: JSON text


def _int_type(values: list[int]) -> pa.DataType:
    """int64, or uint64 for non-negative values beyond it (seeds reach 2⁶⁴ − 1), else JSON
    text: every integer is stored exactly."""
    if all(-2**63 <= v < 2**63 for v in values):
        return pa.int64()
    return pa.uint64() if all(0 <= v < 2**64 for v in values) else pa.string()


def table_schema(spec: CampaignSpec, metric_names: Iterable[str]) -> pa.Schema:
    """The one schema of a campaign's table: fixed, compared, drawn, then metric columns
    (sorted)."""
    inputs = compared_schema(spec) + drawn_schema(spec)
    taken = {name for name, _ in FIXED} | {name for name, _ in inputs}
    metrics = [(m, METRICS.get(m, pa.float64())) for m in sorted(set(metric_names) - taken)
               if m != "algorithm"]
    return pa.schema(FIXED + inputs + metrics)


def record_path(out_dir: Path, run: str) -> Path:
    return out_dir / RUNS_DIR / f"{run}.json"


def write_record(out_dir: Path, record: RunRecord) -> None:
    """Make one finished run durable: temporary file, fsync, rename, fsync the folder."""
    path = record_path(out_dir, record.run_id)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    with tmp.open("w") as f:
        json.dump(record.to_json(), f, sort_keys=True, allow_nan=True)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@dataclass
class Runs:
    """The run records of a campaign folder, by run id, and those that cannot be read."""

    records: dict[str, RunRecord]
    damaged: list[str]
    """``runs/<id>.json: why`` of each unreadable record (the run counts as not flown)."""


def read_runs(out_dir: Path, spec: CampaignSpec) -> Runs:
    """Every complete record (a half-written ``.tmp`` does not count). A record that is not
    the JSON of its run (truncated, emptied by a full disk, edited) is listed as damaged."""
    runs, layout = Runs({}, []), RecordLayout.of(spec)
    folder = out_dir / RUNS_DIR
    for path in sorted(folder.glob("*.json")) if folder.is_dir() else []:
        try:
            record = read_record(path, layout)
        except DamagedRecord as exc:
            runs.damaged.append(f"{path}: {str(exc).splitlines()[0] if str(exc) else 'empty'}")
            continue
        runs.records[path.stem] = record
    return runs


def read_record(path: Path, layout: RecordLayout) -> RunRecord:
    """``runs/<id>.json``; DamagedRecord when it is not the JSON of that run (OSError when
    it cannot be read)."""
    try:
        data = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as exc:
        raise DamagedRecord(str(exc)) from None
    return RunRecord.from_json(data, path, layout)


def read_records(out_dir: Path, spec: CampaignSpec) -> list[RunRecord]:
    """The readable records in table order (draw, then run id)."""
    records = read_runs(out_dir, spec).records.values()
    return sorted(records, key=lambda r: (r.draw, r.run_id))


def compact(out_dir: Path, spec: CampaignSpec) -> pa.Table:
    """Rewrite ``results.parquet`` from every readable run record (atomically); returns the
    table."""
    # Records written before lists were split into columns hold them whole: split them here.
    records = [flatten(r.to_json()) for r in read_records(out_dir, spec)]
    metrics = {key for r in records for key in r} - {name for name, _ in FIXED}
    schema = table_schema(spec, metrics)
    columns = {f.name: [_cell(r.get(f.name), f.type) for r in records] for f in schema}
    table = pa.Table.from_pydict(columns, schema=schema)
    tmp = out_dir / f"{RESULTS}.{os.getpid()}.tmp"  # report may rebuild while a run compacts
    pq.write_table(table, tmp)
    os.replace(tmp, out_dir / RESULTS)
    return table


def _cell(value: Any, kind: pa.DataType) -> Any:
    if value is None or (isinstance(value, float) and math.isnan(value) and kind != pa.float64()):
        return None
    if kind == pa.string() and not isinstance(value, str):
        return json.dumps(value, sort_keys=True)
    if kind == pa.float64() and isinstance(value, bool):
        return float(value)
    return value


def read_table(out_dir: Path, spec: CampaignSpec,
               note: Callable[[str], None] = lambda line: None) -> pa.Table:
    """``results.parquet``; rebuilt from ``runs/`` (and ``note`` says so) when it is missing
    (a killed campaign never compacted) or unreadable (truncated)."""
    path = out_dir / RESULTS
    try:
        return pq.read_table(path)
    except FileNotFoundError:
        why = "is missing"
    except (OSError, pa.ArrowException) as exc:
        why = f"is damaged ({str(exc).splitlines()[0]})"
    runs = read_runs(out_dir, spec)
    if not runs.records:
        raise SpecError(f"{out_dir}: no results: {RESULTS} {why} and {RUNS_DIR}/ holds no "
                        "finished run; fly them with `dmpc-codegen campaign run SPEC.yaml "
                        f"--out {out_dir} --resume`")
    table = compact(out_dir, spec)
    note(f"{path} {why}: rebuilt from the {len(runs.records)} run records in "
         f"{out_dir / RUNS_DIR}" + (f" ({len(runs.damaged)} damaged, left out)"
                                    if runs.damaged else ""))
    return table
