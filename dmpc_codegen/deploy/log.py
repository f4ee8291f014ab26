"""An agent's JSON-lines log: one record per line, flushed per line (readable after a crash).

Record types (the ``type`` key): ``header`` (role, algorithm, backend, resolved config,
session), ``step`` (one per loop iteration, the simulator's row fields for this vehicle),
``plan`` (the agent's own predicted plan, when its step emitted one: :func:`plan_record`),
``event`` (something that happened between steps, e.g. ``peer_restarted``) and ``footer``
(counters and percentiles). A new record type is one more entry in RECORD_TYPES and a
``write`` of a dict with that ``type``; readers skip types they do not know.

The file is opened only once the handshake has succeeded, so a failed start never destroys
the log of a previous run; that the path is writable is checked before the handshake.
:class:`JsonLinesLog` writes a log, :meth:`AgentLog.read` reads one back.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import MAX_STEPS
from ..errors import DmpcError

LOG_FORMAT = "dmpc-agent-log/1"
RECORD_TYPES = ("header", "step", "plan", "event", "footer")
PLAN_DECIMALS = 4
"""Plan points are logged to 0.1 mm: a plan is a prediction, and full float precision would
triple the log's size (plans are most of it)."""


def _jsonable(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, bytes):
        return value.hex()
    raise TypeError(f"{type(value).__name__} is not JSON serializable")


def plan_record(step: int, start: int, points) -> dict:
    """The ``plan`` record of the plan (points (n, 3): x, y, h; :mod:`dmpc_codegen.plans`)
    an agent emitted at ``step``, whose first point is the state at ``start``. A NaN height
    (a horizontal-only plan) is written as null, so the line stays standard JSON."""
    xyz = [[None if v != v else round(float(v), PLAN_DECIMALS) for v in p] for p in points]
    return {"type": "plan", "step": int(step), "start": int(start), "xyz": xyz}


def plan_of_record(record: dict) -> tuple[int, int, np.ndarray]:
    """(step, start, points (n, 3), null heights as NaN) of a ``plan`` record; ValueError
    naming the field that is missing or malformed."""
    for key in ("step", "start"):
        if not isinstance(record.get(key), int) or isinstance(record.get(key), bool):
            raise ValueError(f"plan record without an integer {key!r}")
    if not 0 <= record["start"] <= record["step"] <= MAX_STEPS:
        # A plan starts at or before the step that emitted it (cascade: its outer start).
        raise ValueError(f"plan record's start {record['start']} and step {record['step']} "
                         f"are not 0 <= start <= step <= {MAX_STEPS}")
    try:
        points = np.array(record.get("xyz"), dtype=float)
    except (TypeError, ValueError):
        points = None
    if points is None or points.ndim != 2 or points.shape[1] != 3 or not len(points):
        raise ValueError("plan record's 'xyz' is not a list of [x, y, h] points")
    # Only a height may be absent (null: the USV plans none); nothing else non-finite.
    if not (np.isfinite(points[:, :2]).all() and not np.isinf(points[:, 2]).any()):
        raise ValueError("plan record's 'xyz' holds a non-finite coordinate")
    return record["step"], record["start"], points


class JsonLinesLog:
    """One JSON object per line at ``path``, opened by :meth:`open`."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.file = None

    def check_writable(self) -> None:
        """Raise DmpcError now if the log could not be written later (nothing is replaced)."""
        if self.path.is_dir():
            raise DmpcError(f"--log: {self.path} is a directory")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile(dir=self.path.parent, prefix=".probe-"):
                pass
        except OSError as exc:
            raise DmpcError(f"--log: cannot write to {self.path.parent}: "
                            f"{exc.strerror or exc}") from None
        if self.path.exists() and not os.access(self.path, os.W_OK):
            raise DmpcError(f"--log: {self.path} is not writable")

    @property
    def is_open(self) -> bool:
        return self.file is not None and not self.file.closed

    def open(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.file = self.path.open("w")

    def write(self, record: dict) -> None:
        if record.get("type") not in RECORD_TYPES:
            raise ValueError(f"unknown log record type {record.get('type')!r}")
        self.file.write(json.dumps(record, default=_jsonable, allow_nan=True) + "\n")
        self.file.flush()

    def event(self, step: int, name: str, **fields) -> None:
        self.write({"type": "event", "step": step, "event": name, **fields})

    def close(self) -> None:
        if self.is_open:
            self.file.close()


class LogError(DmpcError):
    """A file that is not a readable agent log (its path and line in the message)."""


def _records(path: Path) -> list[tuple[int, dict]]:
    """(line number, record) of every JSON line; only the last line may be cut off."""
    try:
        lines = path.read_text().splitlines()
    except UnicodeDecodeError:
        raise LogError(f"{path}: not an agent log (not a text file)") from None
    records = []
    for number, line in enumerate(lines, 1):
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            if number == len(lines):
                continue  # the process died while writing this line
            raise LogError(f"{path}:{number}: not a JSON line") from None
        if not isinstance(record, dict):
            raise LogError(f"{path}:{number}: expected a JSON object")
        records.append((number, record))
    return records


@dataclass(frozen=True)
class AgentLog:
    """One agent's log as read back (:meth:`read`)."""

    path: Path
    header: dict
    rows: list[dict]
    """The ``step`` records, in file order."""
    plans: list[tuple[int, int, np.ndarray]]
    """(step, start, points) of each ``plan`` record (:func:`plan_of_record`)."""
    footer: dict | None
    """None: the agent did not finish (killed)."""

    @classmethod
    def read(cls, path: str | Path) -> AgentLog:
        """The log at ``path``; a truncated last line is ignored; LogError naming the file
        (and line) when it is not an agent log."""
        path = Path(path)
        if not path.is_file():
            raise LogError(f"{path}: no such agent log")
        header, footer, rows, plans = None, None, [], []
        for number, record in _records(path):
            kind = record.get("type")
            if kind == "header":
                header = record
            elif kind == "step":
                if not isinstance(record.get("step"), int):
                    raise LogError(f"{path}:{number}: step row without an integer 'step'")
                rows.append(record)
            elif kind == "plan":
                plans.append(_plan(path, number, record, plans))
            elif kind == "footer":
                footer = record
        if header is None or header.get("format") != LOG_FORMAT:
            raise LogError(f"{path}: not an agent log (no {LOG_FORMAT} header; did the agent start?)")
        if not rows:
            raise LogError(f"{path}: the agent log has no steps")
        return cls(path, header, rows, plans, footer)


def _plan(path: Path, number: int, record: dict, plans: list) -> tuple[int, int, np.ndarray]:
    try:
        plan = plan_of_record(record)
    except ValueError as exc:
        raise LogError(f"{path}:{number}: {exc}") from None
    if plans and plan[0] <= plans[-1][0]:
        raise LogError(f"{path}:{number}: plan record of step {plan[0]} after one of step "
                       f"{plans[-1][0]}: plan steps must increase")
    return plan
