"""The record of one campaign run, as the worker builds it and ``runs/<id>.json`` holds it.

On disk a record is one flat JSON object: the fixed keys, the compared column, the drawn
columns and the flattened summary side by side (the table's columns). :class:`RecordLayout`
says which of the columns are inputs, so a record read back is the one that was written.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .spec import CampaignSpec


class DamagedRecord(ValueError):
    """A run record that is not the JSON of its run (the run counts as not flown)."""


@dataclass(frozen=True)
class RecordLayout:
    """Which of a record's columns are inputs: the compared key's and the varied keys'."""

    compared: str | None = None
    varied: tuple[str, ...] = ()

    @classmethod
    def of(cls, spec: CampaignSpec) -> RecordLayout:
        return cls(spec.compared_key, tuple(spec.vary))

    def is_drawn(self, column: str) -> bool:
        """A varied key's column: the key, a vector's ``KEY[i]`` or a polar's ``KEY.speed``."""
        return any(column == key or column.startswith((f"{key}[", f"{key}."))
                   for key in self.varied)


@dataclass(frozen=True)
class RunRecord:
    """One finished run: who it is, what it flew, and its flattened summary (or its error)."""

    run_id: str
    algorithm: str
    draw: int
    """The draw's index (the runs of every algorithm and compared value share it)."""
    seed: int
    version: str
    config_hash: str | None
    """SHA-256 of the run's resolved config; None when building the config raised."""
    error: str | None
    """``Type: message`` (first line) of a run that raised; None for a landing."""
    wall_time_s: float
    compared: dict[str, Any] = field(default_factory=dict)
    """The compared key's column and the run's value (empty without a compared key)."""
    drawn: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)
    """The flattened summary (dotted and indexed columns); empty for a run that raised."""

    @property
    def landed(self) -> bool:
        return bool(self.metrics.get("landed"))

    @property
    def unsafe(self) -> bool:
        """The run had a step that violated the safety region."""
        return (self.metrics.get("safety_violation_steps") or 0) > 0

    def to_json(self) -> dict[str, Any]:
        """The flat JSON object of ``runs/<id>.json``."""
        return {"run_id": self.run_id, "algorithm": self.algorithm, "draw": self.draw,
                "seed": self.seed, "version": self.version, "error": self.error,
                "config_hash": self.config_hash, **self.compared, **self.drawn,
                **self.metrics, "wall_time_s": self.wall_time_s}

    @classmethod
    def from_json(cls, data: Any, source: Path, layout: RecordLayout) -> RunRecord:
        """The record ``data`` (parsed JSON) read from ``source`` (``runs/<id>.json``);
        DamagedRecord when it is not the record of that run."""
        if not (isinstance(data, dict) and data.get("run_id") == source.stem
                and isinstance(data.get("draw"), int) and "error" in data):
            raise DamagedRecord("not the record of this run")
        columns = {k: v for k, v in data.items() if k not in FIXED_KEYS}
        compared = {k: v for k, v in columns.items() if k == layout.compared}
        drawn = {k: v for k, v in columns.items() if k not in compared and layout.is_drawn(k)}
        metrics = {k: v for k, v in columns.items() if k not in compared and k not in drawn}
        return cls(data["run_id"], data.get("algorithm"), data["draw"], data.get("seed"),
                   data.get("version"), data.get("config_hash"), data["error"],
                   data.get("wall_time_s"), compared, drawn, metrics)


FIXED_KEYS = ("run_id", "algorithm", "draw", "seed", "version", "error", "config_hash",
              "wall_time_s")
"""The keys every record has (the table's fixed columns)."""
