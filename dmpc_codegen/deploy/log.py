"""An agent's JSON-lines log: one record per line, flushed per line (readable after a crash).

Record types (the ``type`` key): ``header`` (role, algorithm, backend, resolved config,
session), ``step`` (one per loop iteration, the simulator's row fields for this vehicle),
``plan`` (the agent's own predicted plan, when its step emitted one: :func:`plan_record`),
``event`` (something that happened between steps, e.g. ``peer_restarted``) and ``footer``
(counters and percentiles). A new record type is one more entry in RECORD_TYPES and a
``write`` of a dict with that ``type``; readers skip types they do not know.

The file is opened only once the handshake has succeeded, so a failed start never destroys
the log of a previous run; that the path is writable is checked before the handshake.
"""

from __future__ import annotations

import json
import os
import tempfile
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
