"""Keys added to the schema after campaign folders and generated solvers were first written:
the one list of them (:data:`LATER_KEYS`), and what each leaves out while at its default.

Campaign folders have recorded their resolved base config and each run's config hash since
b23b0c1; generated solver folders are keyed by :func:`~.root.config_hash`. A key added
since is, at its default, the config those older records describe (new behaviour is off by
default), so each later key is listed once here with what it is left out of at its default:

- :attr:`LeftOut.RECORDS` — a comparison with a record that lacks it (:func:`as_recorded`:
  ``campaign run --resume`` and ``campaign replay`` of a folder recorded before it existed);
- :attr:`LeftOut.QP_HASH` — that, and :func:`~.root.config_hash` (the generated solver
  sets of a config that does not set it keep their hash);
- :attr:`LeftOut.DUMPS` — that, and every dump of its section (``to_dict``, so also the run
  records' resolved hash and the deployed agents' config digest); only sections deriving
  from ``problem._LaterKeys`` honour it.

A key added to a section is one line appended to :data:`LATER_KEYS`, e.g.
``Later("landing.my_key", QP_HASH, "my-branch")`` (QP_HASH unless the key at its default
changes a QP, which new behaviour off by default never does). ``*`` in a path stands for any
key (the problem entries of ``solver.problems``). A section added whole is one line for the
section. tests/test_later_keys.py fails for a key of the schema neither there at b23b0c1 nor
covered here, and for a line here naming no key.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from functools import cache
from typing import Any

from pydantic import BaseModel
from pydantic_core import to_jsonable_python


class LeftOut(IntEnum):
    """What a later key at its default is left out of; each includes the ones before it."""

    RECORDS = 1
    QP_HASH = 2
    DUMPS = 3


RECORDS, QP_HASH, DUMPS = LeftOut.RECORDS, LeftOut.QP_HASH, LeftOut.DUMPS


@dataclass(frozen=True)
class Later:
    """One later key: its dotted path, what it is left out of at its default, the commit."""

    path: str
    left_out: LeftOut
    since: str


LATER_KEYS: tuple[Later, ...] = (
    Later("world.sea", RECORDS, "a28fe0a"),
    Later("world.seed", RECORDS, "a28fe0a"),
    Later("world.sensors", RECORDS, "a28fe0a"),
    Later("world.touchdown", RECORDS, "a28fe0a"),
    Later("world.uav", RECORDS, "a28fe0a"),
    Later("world.wind", RECORDS, "a28fe0a"),
    Later("estimation", RECORDS, "54ecaf6"),
    Later("safety.require_usv_plan", RECORDS, "b75d892"),
    Later("world.sea.current_mps", RECORDS, "b75d892"),
    Later("world.sea.wave_drift_mps2_per_m2", RECORDS, "b75d892"),
    Later("solver.sigma", QP_HASH, "5c15ff0"),
    Later("solver.alpha", QP_HASH, "5c15ff0"),
    Later("solver.adaptive_rho_interval", QP_HASH, "5c15ff0"),
    Later("solver.scaling", QP_HASH, "5c15ff0"),
    Later("solver.problems", QP_HASH, "5c15ff0"),
    Later("solver.problems.*", QP_HASH, "5c15ff0"),  # an entry left null
    Later("safety.max_wind_mps", RECORDS, "3e6b8ac"),
    Later("landing.max_closing_speed_mps", RECORDS, "f2d60a1"),
    Later("landing.late_closing_speed_mps", RECORDS, "f2d60a1"),
    Later("landing.max_tilt_deg", RECORDS, "f2d60a1"),
    Later("landing.late_tilt_deg", RECORDS, "f2d60a1"),
    Later("landing.band_sigmas", RECORDS, "f2d60a1"),
    Later("landing.decision_height_m", RECORDS, "f2d60a1"),
    Later("landing.abort_below_m", RECORDS, "f2d60a1"),
    Later("landing.max_wait_s", RECORDS, "f2d60a1"),
    Later("solver.problems.*.relax_initial_rows", RECORDS, "6243f47"),
    Later("solver.problems.vertical.height_gate", RECORDS, "6243f47"),
    Later("landing", RECORDS, "94eda31"),
    Later("world.sensors.deck", RECORDS, "94eda31"),
    Later("solver.problems.*.polish", RECORDS, "4760cec"),
    Later("world.sensors.deck.history_s", RECORDS, "29e62c7"),
    Later("safety.distance_backoff_m", RECORDS, "141088c"),
    Later("world.sensors.disturbance_sigma_mps2", RECORDS, "3dbb636"),
    Later("landing.touchdown_closing_mps", RECORDS, "50e9f5a"),
    Later("landing.touchdown_k_l", RECORDS, "50e9f5a"),
    Later("landing.tilt_band_sigmas", RECORDS, "87df90a"),
    Later("landing.deck_predictor.method", RECORDS, "5ac7d96"),
    Later("landing.deck_predictor.memory_s", RECORDS, "5ac7d96"),
    Later("landing.deck_predictor.lags_s", RECORDS, "5ac7d96"),
    Later("landing.deck_predictor.ridge", RECORDS, "5ac7d96"),
    Later("landing.deck_predictor.regression_hz", RECORDS, "5ac7d96"),
    Later("landing.deck_predictor.max_lead_s", RECORDS, "5ac7d96"),
    Later("landing.deck_predictor.warmup_lags_s", RECORDS, "5ac7d96"),
    Later("landing.deck_predictor.cross_channels", RECORDS, "886379f"),
    Later("landing.deck_predictor.warmup_ridge", RECORDS, "886379f"),
    Later("landing.deck_predictor.sliced", RECORDS, "bce069c"),
    Later("solver.duality_gap_eps", DUMPS, "02e46e7"),
    Later("solver.problems.*.duality_gap_eps", DUMPS, "02e46e7"),
    Later("solver.problems.*.fallback", DUMPS, "02e46e7"),
    Later("landing.max_pad_rise_mps", QP_HASH, "408c913"),
    Later("landing.max_pad_accel_mps2", QP_HASH, "408c913"),
    Later("landing.floor_band_s", QP_HASH, "408c913"),
    Later("solver.piqp_kkt_solver", DUMPS, "8ac0e17"),
    Later("solver.problems.*.piqp_kkt_solver", DUMPS, "8ac0e17"),
    Later("landing.contact_span_s", QP_HASH, "b9ddaff"),
    Later("safety.max_wind_hold_s", QP_HASH, "96dca45"),
    Later("landing.go_around_tilt_deg", QP_HASH, "aeaf282"),
    Later("landing.observe_own_vertical", QP_HASH, "f20530f"),
    Later("landing.touchdown_push_m", QP_HASH, "1ad7edf"),
    Later("landing.commit_distance_m", QP_HASH, "748da73"),
    Later("landing.go_around_distance_m", QP_HASH, "748da73"),
    Later("landing.off_centre", QP_HASH, "748da73"),
    Later("landing.distance_lead_s", QP_HASH, "bf6d453"),
    Later("landing.centre_wait_s", QP_HASH, "fa2f8b3"),
    Later("landing.saturated_descent", QP_HASH, "tilt"),
)
"""Every key added since b23b0c1, in the order they arrived: append new keys at the end."""


@cache
def later_key(path: tuple[str, ...]) -> Later | None:
    """The registered entry of the key at ``path`` (``("solver", "sigma")``), None if none."""
    for entry in LATER_KEYS:
        parts = entry.path.split(".")
        if len(parts) == len(path) and all(p in ("*", k) for p, k in zip(parts, path)):
            return entry
    return None


@cache
def undumped(section: str) -> tuple[str, ...]:
    """The keys of ``section`` (a path as written in LATER_KEYS) left out of its dumps at
    their default."""
    return tuple(e.path.rpartition(".")[2] for e in LATER_KEYS
                 if e.left_out >= DUMPS and e.path.rpartition(".")[0] == section)


def _at_default(model: BaseModel, key: str, value: Any) -> bool:
    field = type(model).model_fields[key]
    return value == to_jsonable_python(field.get_default(call_default_factory=True))


def without_later_keys(model: BaseModel, left_out: LeftOut, recorded: dict | None = None,
                       path: tuple[str, ...] = ()) -> dict[str, Any]:
    """``model``'s JSON dump without its later keys left out of ``left_out`` (or more) that
    are at their default; with ``recorded``, only those ``recorded`` lacks (a lacking key set
    otherwise stays: a real change)."""
    kept = {}
    for key, value in model.model_dump(mode="json").items():
        where = (*path, key)
        entry = later_key(where)
        if (entry is not None and entry.left_out >= left_out
                and (recorded is None or key not in recorded) and _at_default(model, key, value)):
            continue
        inner = getattr(model, key)
        below = recorded.get(key) if recorded is not None else {}
        if isinstance(inner, BaseModel) and isinstance(below, dict):
            value = without_later_keys(inner, left_out, below if recorded is not None else None,
                                       where)
        kept[key] = value
    return kept


def as_recorded(model: BaseModel, recorded: dict[str, Any]) -> dict[str, Any]:
    """``model``'s resolved data as a record of code before its later keys existed holds it:
    without the keys ``recorded`` lacks that are registered and at their default."""
    return without_later_keys(model, RECORDS, recorded)


__all__ = ["DUMPS", "LATER_KEYS", "QP_HASH", "RECORDS", "Later", "LeftOut", "as_recorded",
           "later_key", "undumped", "without_later_keys"]
