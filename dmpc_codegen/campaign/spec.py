"""The campaign spec: which scenario, which algorithms, how many draws of which config keys.

A spec is YAML validated like a config (one-line ``key: message`` errors, :class:`SpecError`)::

    base: ../scenarios/comm_loss.yaml      # relative to the spec file
    algorithms: [centralized, distributed, cascade]
    runs: 300                              # draws per algorithm (per grid cell)
    seed: 1
    vary:
      initial.usv.position: {uniform: [[-20, -20], [20, 20]]}
      comms.dropouts[0].start_s: {uniform: [0.5, 8.0]}
      comms.delay_steps: {choice: [0, 1, 2]}
      comms.loss_probability: {grid: [0.0, 0.1, 0.3]}
      world.wind.mean_mps: {polar: {speed: [0, 12], direction_deg: [0, 360]}}
    compare:                               # optional, one key: every draw flown with each
      estimation.disturbance: [off, on]    # value too, so the values are paired like algorithms
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..config.loader import parse_yaml
from ..errors import ConfigError, DmpcError


class SpecError(DmpcError):
    """A campaign spec is missing, malformed, or one of its draws makes an invalid config."""


Vector = list[float]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class Uniform(_Strict):
    """``uniform: [low, high]`` for a scalar, ``[[lows…], [highs…]]`` for a vector."""

    uniform: list[float | Vector] = Field(min_length=2, max_length=2)

    @model_validator(mode="after")
    def _ordered(self) -> Uniform:
        low, high = self.uniform
        lows, highs = (low if isinstance(low, list) else [low]), (high if isinstance(high, list) else [high])
        if len(lows) != len(highs) or not lows or isinstance(low, list) != isinstance(high, list):
            raise ValueError(f"lows and highs must have one common length, got {low} and {high}")
        if any(not (math.isfinite(a) and math.isfinite(b) and a <= b) for a, b in zip(lows, highs)):
            raise ValueError(f"need finite low <= high, got {low} and {high}")
        return self


class NormalParams(_Strict):
    mean: float = Field(allow_inf_nan=False)
    """Mean of the untruncated normal."""
    std: float = Field(gt=0, allow_inf_nan=False)
    """Standard deviation of the untruncated normal."""
    low: float = -math.inf
    """Draws below are redrawn (truncation)."""
    high: float = math.inf
    """Draws above are redrawn (truncation)."""

    @model_validator(mode="after")
    def _ordered(self) -> NormalParams:
        if not self.low < self.high:
            raise ValueError(f"need low < high, got {self.low} and {self.high}")
        return self


class Normal(_Strict):
    """``normal: {mean, std, low, high}``: a normal truncated to [low, high]."""

    normal: NormalParams


class Choice(_Strict):
    """``choice: [values…]``: one of the values, equally likely."""

    choice: list[Any] = Field(min_length=1)


class PolarParams(_Strict):
    speed: list[float] = Field(min_length=2, max_length=2)
    """[low, high] of the vector's length, drawn uniformly (0 ≤ low ≤ high)."""
    direction_deg: list[float] = Field(default=[0.0, 360.0], min_length=2, max_length=2)
    """[low, high] of its direction (deg, counter-clockwise from +x), drawn uniformly."""

    @model_validator(mode="after")
    def _ordered(self) -> PolarParams:
        (s0, s1), (d0, d1) = self.speed, self.direction_deg
        if not all(map(math.isfinite, (s0, s1, d0, d1))) or not 0 <= s0 <= s1 or not d0 <= d1:
            raise ValueError(f"need finite 0 <= speed low <= high and direction low <= high, "
                             f"got speed {self.speed} and direction_deg {self.direction_deg}")
        return self


class Polar(_Strict):
    """``polar: {speed: [low, high], direction_deg: [low, high]}``: a 2-vector
    [s cos θ, s sin θ] with its length s and direction θ each uniform (a wind or current
    "0–12 m/s from every direction"; uniform per axis would favour the diagonals)."""

    polar: PolarParams


class Grid(_Strict):
    """``grid: [values…]``: every value; the grid keys form a full factorial."""

    grid: list[Any] = Field(min_length=1)


Distribution = Uniform | Normal | Choice | Polar | Grid
RESERVED = ("algorithm", "seed")
"""Config keys every run's own: ``algorithm`` from ``algorithms:``, ``seed`` from the draw."""
_KINDS = {"uniform": Uniform, "normal": Normal, "choice": Choice, "polar": Polar, "grid": Grid}
LABEL = re.compile(r"[A-Za-z0-9_.+]+")
"""A compared value that is written like this names its runs (``cascade-on-000017``)."""


class CampaignSpec(_Strict):
    """One campaign: every algorithm flies the same draws, so comparisons are paired."""

    base: str
    """The scenario every run starts from (a path relative to the spec file)."""
    algorithms: list[Literal["centralized", "distributed", "cascade"]] = Field(min_length=1)
    """Algorithms compared; each flies every draw."""
    runs: int = Field(ge=1, le=1_000_000)
    """Draws per algorithm (per grid cell when there are grid keys)."""
    seed: int = Field(default=0, ge=0, lt=2**63)
    """Campaign seed: draw i's values and run seed derive from it (numpy SeedSequence)."""
    vary: dict[str, Distribution] = Field(default_factory=dict)
    """Config key path (list elements by index: ``comms.dropouts[0].start_s``) ──► distribution."""
    compare: dict[str, list[Any]] = Field(default_factory=dict)
    """One config key path ──► its values (at least two, distinct): every draw is flown by
    every algorithm with each value (same draw values and run seed), so runs are paired
    across the values as across algorithms; empty: no compared factor."""

    @model_validator(mode="before")
    @classmethod
    def _pick_kinds(cls, data: Any) -> Any:
        vary = data.get("vary") if isinstance(data, dict) else None
        if isinstance(vary, dict):
            data = dict(data, vary={key: _distribution(key, value) for key, value in vary.items()})
        return data

    @model_validator(mode="after")
    def _distinct_algorithms(self) -> CampaignSpec:
        if len(set(self.algorithms)) != len(self.algorithms):
            raise ValueError(f"algorithms: listed twice in {self.algorithms}")
        return self

    @model_validator(mode="after")
    def _no_reserved_keys(self) -> CampaignSpec:
        # The campaign sets these per run (and records them in its own columns): a drawn
        # value would be overridden or would override them behind the record's back.
        reserved = [key for key in self.vary if re.split(r"[.\[]", key)[0] in RESERVED]
        if reserved:
            raise ValueError(f"vary: {', '.join(reserved)} cannot be varied: the campaign sets "
                             "algorithm (list them in algorithms:) and seed (drawn per run "
                             "from the campaign seed:)")
        return self

    @model_validator(mode="after")
    def _compared_key(self) -> CampaignSpec:
        if len(self.compare) > 1:
            raise ValueError(f"compare: one key only (a paired factor), got {list(self.compare)}")
        for key, values in self.compare.items():
            if re.split(r"[.\[]", key)[0] in RESERVED:
                raise ValueError(f"compare: {key} cannot be compared: the campaign sets "
                                 "algorithm (list them in algorithms:) and seed")
            overlap = [v for v in self.vary if _nested(v, key) or _nested(key, v)]
            if overlap:
                raise ValueError(f"compare: {key} is also varied ({overlap[0]}); a key is "
                                 "either drawn or compared")
            shown = [_json(v) for v in values]
            if len(values) < 2 or len(set(shown)) != len(shown):
                raise ValueError(f"compare.{key}: needs at least two distinct values, got "
                                 f"{values}")
        return self

    @property
    def compared_key(self) -> str | None:
        """The compared config key, or None."""
        return next(iter(self.compare), None)

    @property
    def compared_values(self) -> list[Any]:
        """The compared key's values; ``[None]`` (one value, no key) without one."""
        return self.compare[self.compared_key] if self.compare else [None]

    @property
    def compared_labels(self) -> list[str]:
        """How each compared value names its runs: the value itself when it is a plain word or
        number (``off``, ``on``, ``0.5``), else ``c0``, ``c1``, … by position."""
        if not self.compare:
            return [""]
        labels = [v if isinstance(v, str) else _json(v) for v in self.compared_values]
        if all(LABEL.fullmatch(label) for label in labels) and len(set(labels)) == len(labels):
            return labels
        return [f"c{j}" for j in range(len(labels))]

    @property
    def grid_keys(self) -> list[str]:
        return [key for key, dist in self.vary.items() if isinstance(dist, Grid)]

    @property
    def cells(self) -> int:
        return math.prod(len(self.vary[key].grid) for key in self.grid_keys)


def _nested(inner: str, outer: str) -> bool:
    """Whether key path ``inner`` is ``outer`` or inside it (``world.sea.current_mps`` in
    ``world.sea``)."""
    return inner == outer or (inner.startswith(outer) and inner[len(outer)] in ".[")


def _json(value: Any) -> str:
    return json.dumps(value, sort_keys=True)


def _distribution(key: str, value: Any) -> Any:
    if not (isinstance(value, dict) and len(value) == 1 and next(iter(value)) in _KINDS):
        raise SpecError(f"vary.{key}: expected one of {{{', '.join(_KINDS)}}}: …, got {value!r}")
    kind = next(iter(value))
    try:
        return _KINDS[kind].model_validate(value)
    except ValidationError as exc:
        raise SpecError(f"vary.{key}{_first_error(exc, lead='.')}") from None


def _first_error(exc: ValidationError, lead: str = "") -> str:
    """``where: message`` of pydantic's first error (``lead`` joins it to an outer path)."""
    err = exc.errors()[0]
    where = ".".join(str(part) for part in err["loc"])
    message = err["msg"].removeprefix("Value error, ")
    return f"{lead}{where}: {message}" if where else f": {message}" if lead else message


def load_spec(path: str | Path) -> tuple[CampaignSpec, Path]:
    """(spec, resolved base scenario path) of a spec file; :class:`SpecError` on bad input."""
    path = Path(path)
    try:
        data = parse_yaml(path.read_text())  # as configs are read: YAML 1.2, no duplicate keys
    except OSError as exc:
        raise SpecError(f"{path}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise SpecError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    except ConfigError as exc:
        raise SpecError(f"{path}: {exc}") from None
    spec = parse_spec(data, str(path))
    base = (path.parent / spec.base).resolve()
    if not base.is_file():
        raise SpecError(f"{path}: base: no such file {base}")
    return spec, base


def parse_spec(data: Any, source: str = "spec") -> CampaignSpec:
    if not isinstance(data, dict):
        raise SpecError(f"{source}: expected a mapping of spec keys, got {type(data).__name__}")
    try:
        return CampaignSpec.model_validate(data)
    except SpecError as exc:
        raise SpecError(f"{source}: {exc}") from None
    except ValidationError as exc:
        raise SpecError(f"{source}: {_first_error(exc)}") from None
