"""Building blocks of the schema: the frozen strict base model and the constrained types.

Every bound is an annotation (:class:`Range`, :class:`Length`) that both validates with the
project's wording (``must be positive, got 0.0``) and appears in the JSON Schema
(``minimum``/``maximum``, ``minItems``/``maxItems``), so editors and the loader agree.
Lists are accepted from YAML and stored as tuples, so a validated config cannot change.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict
from pydantic_core import core_schema

# What the code can honour: beyond these the models overflow, OSQP rejects
# the data (|value| > 1e30 is its infinity) or a run does not fit in memory and time.
MAX_POSITION_M = 1e4
"""|p| bound (m) on each position component of the initial states."""
MAX_SPEED_MS = 100.0
"""|v| bound (m/s) on initial and desired velocity components and on speed limits."""
MAX_WEIGHT = 1e9
"""Upper bound on every cost weight (the QP data stays far below OSQP's 1e30 infinity)."""
MAX_HORIZON = 50_000
"""Upper bound on every horizon N: above ``bench horizon --max-n`` (20000), below the size at
which building the QPs exhausts memory (10⁷ ran 75 s into std::bad_alloc)."""
MAX_STEPS = 200_000
"""Upper bound on duration_s / sample_time, the steps of one run: 2.8 h at 20 Hz. The
simulator keeps one log row per step (~1 kB measured: ~0.2 GB at this bound)."""


class RuleError(ValueError):
    """A cross-field rule failed; ``key`` is the dependent key, relative to the model.

    ``{prefix}`` in the message is replaced by the model's path (``safety.``), so a message
    can name a sibling key the way the user writes it.
    """

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


class ConfigModel(BaseModel):
    """Base of every section: strict types, unknown keys rejected, frozen after validation.

    Build configs with :meth:`~.root.Config.from_data` or ``with_overrides`` (ConfigError);
    calling a model directly raises pydantic's ValidationError. (No ``__init__`` override:
    pydantic would then call it for every nested section and lose the key path.)"""

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True, allow_inf_nan=False,
                              validate_default=True, use_attribute_docstrings=True,
                              field_title_generator=lambda name, info: name)


def _number(value: float) -> str:
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e16:
        return str(int(value))
    return str(value)


class _Check:
    """An annotation validating with ``self.check`` after the type's own validation."""

    def __get_pydantic_core_schema__(self, source: Any, handler: Any) -> Any:
        return core_schema.no_info_after_validator_function(self.check, handler(source))

    def check(self, value: Any) -> Any:
        raise NotImplementedError


@dataclass(frozen=True)
class Range(_Check):
    """``lo ≤ value ≤ hi`` (``gt``/``lt`` for open ends), with the project's messages."""

    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None

    def __get_pydantic_json_schema__(self, schema: Any, handler: Any) -> dict[str, Any]:
        json_schema = handler(schema)
        for key, name in (("ge", "minimum"), ("gt", "exclusiveMinimum"),
                          ("le", "maximum"), ("lt", "exclusiveMaximum")):
            if getattr(self, key) is not None:
                json_schema[name] = getattr(self, key)
        return json_schema

    def check(self, value: Any) -> Any:
        low = self.gt if self.gt is not None else self.ge
        too_low = (self.gt is not None and value <= self.gt) or (
            self.ge is not None and value < self.ge)
        too_high = (self.lt is not None and value >= self.lt) or (
            self.le is not None and value > self.le)
        high = self.lt if self.lt is not None else self.le
        if too_low and low == 0:
            raise ValueError(f"must be {'positive' if self.gt is not None else 'non-negative'}, "
                             f"got {value}")
        if too_low and high is not None and low != -high:
            raise ValueError(f"must be {'greater than' if self.gt is not None else 'at least'} "
                             f"{_number(low)}, got {value}")
        if too_low or too_high:
            raise ValueError(f"must be {self.describe()}, got {value}")
        return value

    def describe(self) -> str:
        """``in [0, 1]``, ``at least 2`` or ``at most 5``."""
        low, high = (self.gt if self.gt is not None else self.ge,
                     self.lt if self.lt is not None else self.le)
        if high is None:
            return f"{'greater than' if self.gt is not None else 'at least'} {_number(low)}"
        if low is None:
            return f"{'less than' if self.lt is not None else 'at most'} {_number(high)}"
        return (f"in {'(' if self.gt is not None else '['}{_number(low)}, {_number(high)}"
                f"{')' if self.lt is not None else ']'}")


@dataclass(frozen=True)
class Length(_Check):
    """A list of ``exactly`` entries, or of at most ``most``; stored as a tuple."""

    exactly: int | None = None
    most: int | None = None

    def __get_pydantic_json_schema__(self, schema: Any, handler: Any) -> dict[str, Any]:
        json_schema = handler(schema)
        if self.exactly is not None:
            json_schema["minItems"] = json_schema["maxItems"] = self.exactly
        if self.most is not None:
            json_schema["maxItems"] = self.most
        return json_schema

    def check(self, value: tuple) -> tuple:
        if self.exactly is not None and len(value) != self.exactly:
            raise ValueError(f"must have {self.exactly} entries, got {len(value)}")
        if self.most is not None and len(value) > self.most:
            raise ValueError(f"must have at most {self.most} entries, got {len(value)}")
        return value


def _list_to_tuple(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


def vector(length: int, element: Any = float) -> Any:
    """A list of ``length`` entries of ``element`` (e.g. a bounded float), stored as a tuple."""
    return Annotated[tuple[element, ...], Length(exactly=length), BeforeValidator(_list_to_tuple)]


def sequence(element: Any, most: int) -> Any:
    """A list of at most ``most`` entries of ``element`` (stored as a tuple)."""
    return Annotated[tuple[element, ...], Length(most=most), BeforeValidator(_list_to_tuple)]


Positive = Annotated[float, Range(gt=0)]
NonNegative = Annotated[float, Range(ge=0)]
Weight = Annotated[float, Range(ge=0, le=MAX_WEIGHT)]
"""A cost weight: 0 ≤ w ≤ 1e9."""
Speed = Annotated[float, Range(gt=0, le=MAX_SPEED_MS)]
"""A speed limit (m/s): 0 < v ≤ 100."""
Horizon = Annotated[int, Range(ge=2, le=MAX_HORIZON)]
"""A prediction horizon: 2 ≤ N ≤ 50000."""
Coordinate = Annotated[float, Range(ge=-MAX_POSITION_M, le=MAX_POSITION_M)]
"""A position component (m): |p| ≤ 1e4."""
Velocity = Annotated[float, Range(ge=-MAX_SPEED_MS, le=MAX_SPEED_MS)]
"""A velocity component (m/s): |v| ≤ 100."""
