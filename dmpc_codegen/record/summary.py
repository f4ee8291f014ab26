"""summary.json of a run: the :class:`RunSummary` dataclass and how it is computed from rows.

The same summary comes out of a simulated run and of two merged agent logs (which add
``deployment``). ``summary["key"]`` reads the summary.json value of a field.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..config import Config
from ..errors import DmpcError
from .stats import timing_stats
from .touchdown import world_summary

SAFETY_TOLERANCE_M = 1e-6
"""Margins above −tolerance count as safe (solver tolerance, not a modelling allowance)."""


class SummaryError(DmpcError):
    """A summary.json is malformed (missing or unknown keys, wrong types)."""


@dataclass(frozen=True)
class RunSummary(Mapping):
    algorithm: str
    backend: str
    horizon: int
    """N of the plans the agents exchange (the cascade's outer horizon)."""
    inner_horizon: int | None
    outer_period: int | None
    landed: bool
    """Touched down (height above the pad ≤ landing tolerance) within d_l of the pad centre,
    with the closing speed and pad tilt within ``world.touchdown`` (``touchdown_outcome``)."""
    touched_down: bool
    landing_time_s: float | None
    touchdown_distance_m: float | None
    touchdown_vertical_speed_mps: float | None
    safety_violation_steps: int
    """Rows whose margin is below −SAFETY_TOLERANCE_M, or not a number."""
    min_safety_margin_m: float | None
    """None when no row has a finite margin."""
    iteration_ms: dict
    """UAV iteration time: mean, median, p95, max (ms)."""
    usv_iteration_ms: dict
    deadline_misses: int
    outer_budget_misses: int
    guard_steps: int
    """Steps in which the stale-plan guard replaced the UAV's command."""
    qp_failures: dict
    """Failed solves per agent: {'uav': n, 'usv': n}."""
    messages_sent: int
    messages_lost: int
    """Messages sent but never delivered (lost, or still in flight at the end)."""
    steps: int
    simulated_s: float
    wall_s: float | None
    realtime_factor: float | None
    seed: int
    nan_margin_steps: int = 0
    """Rows whose height or distance is not a number (counted as violations)."""
    fallbacks_applied: dict = field(default_factory=dict)
    """Commands that were not a fresh solution: ``previous_plan`` (a failed solve replaced by
    the last good plan, shifted) and ``stale_plan_guard`` (the guard's climb-and-hold)."""
    no_plan_holds: int = 0
    """Vehicles told to hold because their agent's solve failed with no plan left; the run
    ends there (deployed: the agent stops at the next step)."""
    touchdown_relative_speed_mps: float | None = None
    """Closing speed ż_pad − w (m/s) between UAV and pad at touchdown."""
    touchdown_pad_tilt_deg: float | None = None
    touchdown_heave_m: float | None = None
    """Pad height z_pad (m) at touchdown."""
    touchdown_outcome: str | None = None
    """landed, off_pad, hard_landing or tilted_deck; None without a touchdown."""
    go_arounds: int | None = None
    """``landing.deck: predicted``: descents the UAV broke off (the window closed after it
    committed) and climbed back to the decision height; None with ``fixed``."""
    deck_wait_s: float | None = None
    """``predicted``: time (s) over the pad (d < d_l) waiting for a window."""
    deck_commits: int | None = None
    """``predicted``: final descents begun (commits)."""
    estimation_error_m: dict = field(default_factory=dict)
    """Per agent ({uav, usv}): mean, p95, max of ‖measured − true‖ position (m)."""
    world: dict = field(default_factory=dict)
    """The world's settings (config ``world:``)."""
    deployment: dict | None = None
    """Merged agent logs only: stop reasons, per-agent counters, link statistics."""
    disturbance_estimate: dict | None = None
    """``estimation.disturbance: on`` only: per agent ({uav, usv}) the estimated acceleration
    disturbance (m/s²) at the end of the run (``final``) and its mean over the run."""

    def to_dict(self) -> dict:
        """The summary.json object (``deployment``, ``disturbance_estimate`` only when present)."""
        data = dataclasses.asdict(self)
        for key in _OPTIONAL:
            if data[key] is None:
                del data[key]
        return data

    def __getitem__(self, key: str):
        if key not in self._keys():
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self):
        return iter(self._keys())

    def __len__(self) -> int:
        return len(self._keys())

    def _keys(self) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(self)
                     if not (f.name in _OPTIONAL and getattr(self, f.name) is None))

    @classmethod
    def from_dict(cls, data, source: str = "summary.json") -> RunSummary:
        """Read a summary.json object back; :class:`SummaryError` naming the bad key."""
        if not isinstance(data, dict):
            raise SummaryError(f"{source}: expected a JSON object, got {type(data).__name__}")
        fields = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - set(fields))
        if unknown:
            raise SummaryError(f"{source}: unknown key {unknown[0]!r}")
        required = [n for n, f in fields.items()
                    if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
        missing = [n for n in required if n not in data]
        if missing:
            raise SummaryError(f"{source}: missing key {missing[0]!r}")
        for name in ("iteration_ms", "usv_iteration_ms", "qp_failures"):
            if not isinstance(data[name], dict):
                raise SummaryError(f"{source}: {name}: expected an object")
        for name in ("landed", "touched_down"):
            if not isinstance(data[name], bool):
                raise SummaryError(f"{source}: {name}: expected true or false")
        return cls(**data)


_OPTIONAL = ("deployment", "disturbance_estimate", "go_arounds", "deck_wait_s", "deck_commits")
"""Summary keys written only when the run has them."""


def disturbance_summary(rows: list[dict]) -> dict | None:
    """Per agent: the last and the mean estimated disturbance over the rows that carry it."""
    groups = {"uav": ("uav_dist_x", "uav_dist_y", "uav_dist_z"),
              "usv": ("usv_dist_x", "usv_dist_y")}
    summary = {}
    for role, names in groups.items():
        values = np.array([[r[n] for n in names] for r in rows if names[0] in r], dtype=float)
        if values.size:
            summary[role] = {"final": values[-1].tolist(), "mean": values.mean(axis=0).tolist()}
    return summary or None


def _counter(counters: dict, key: str) -> int:
    return int(counters.get(key, 0))


def _margin_stats(rows: list[dict]) -> tuple[int, int, float | None]:
    """(violation steps, of which not a number, min finite margin) over the rows."""
    margins = np.array([r["margin"] for r in rows], dtype=float)
    nan = ~np.isfinite(margins)
    violations = int((margins[~nan] < -SAFETY_TOLERANCE_M).sum()) + int(nan.sum())
    return violations, int(nan.sum()), float(margins[~nan].min()) if (~nan).any() else None


def _deck_summary(config: Config, uav: dict) -> dict:
    """go_arounds, deck_wait_s, deck_commits from the UAV agent's timing counters (none with
    ``landing.deck: fixed``)."""
    if "go_arounds" not in uav:
        return {}
    return {"go_arounds": int(uav["go_arounds"]), "deck_commits": int(uav["deck_commits"]),
            "deck_wait_s": float(uav["deck_wait_steps"] * config.sample_time)}


def summarize(config: Config, algorithm: str, backend: str, rows: list[dict], counters: dict,
              wall_s: float | None) -> RunSummary:
    final = rows[-1]
    touched = bool(final["uav_h"] <= config.landing_tolerance_m)
    world = world_summary(config, rows, touched)
    landed = bool(touched and world["touchdown_outcome"] == "landed")
    violations, nan_steps, min_margin = _margin_stats(rows)
    uav_ms = [r.get("uav_ms", math.nan) for r in rows[:-1]]
    deadline_ms = config.sample_time * 1e3
    simulated_s = float(final["t"])
    links = [counters.get("uav_to_usv", {}), counters.get("usv_to_uav", {})]
    uav, usv = counters.get("uav", {}), counters.get("usv", {})
    return RunSummary(
        algorithm=algorithm, backend=backend, horizon=config.plan_horizon(algorithm),
        inner_horizon=config.inner_horizon if algorithm == "cascade" else None,
        outer_period=config.outer_period if algorithm == "cascade" else None,
        landed=landed, touched_down=touched,
        landing_time_s=simulated_s if landed else None,
        touchdown_distance_m=float(final["d"]) if touched else None,
        touchdown_vertical_speed_mps=float(-final.get("uav_vz", final["uav_w"])) if touched
        else None,
        safety_violation_steps=violations, min_safety_margin_m=min_margin,
        nan_margin_steps=nan_steps,
        no_plan_holds=_counter(uav, "no_plan_holds") + _counter(usv, "no_plan_holds"),
        iteration_ms=timing_stats(uav_ms),
        usv_iteration_ms=timing_stats([r.get("usv_ms", math.nan) for r in rows[:-1]]),
        deadline_misses=int(sum(v > deadline_ms for v in uav_ms if v == v)),
        outer_budget_misses=_counter(uav, "outer_budget_misses") + _counter(usv, "outer_budget_misses"),
        guard_steps=_counter(uav, "guard_steps"),
        qp_failures={"uav": _counter(uav, "qp_failures"), "usv": _counter(usv, "qp_failures")},
        fallbacks_applied={"previous_plan": _counter(uav, "qp_failures") + _counter(usv, "qp_failures"),
                           "stale_plan_guard": _counter(uav, "guard_steps")},
        messages_sent=sum(_counter(link, "sent") for link in links),
        messages_lost=sum(_counter(link, "lost") for link in links),
        steps=len(rows) - 1, simulated_s=simulated_s, wall_s=wall_s,
        realtime_factor=float(simulated_s / wall_s) if wall_s else None, seed=config.seed,
        disturbance_estimate=disturbance_summary(rows), **_deck_summary(config, uav), **world)
