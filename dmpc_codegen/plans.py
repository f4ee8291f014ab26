"""Each agent's predicted plan at every step: recorded during a run (simulated or deployed),
stored in a run directory's ``plans.npz``.

A plan is the agent's own predicted trajectory as points [x, y, h] (m: world x, y and the
height above the pad). The UAV's carries the heights of its vertical plan x̄_v (problem (2),
``StepOutput.info["plan_xyz"]``); h is NaN where an agent plans only horizontally (the USV;
the exchanged plans x̄_h, x̄_b carry no height).
An agent emits a new plan at some steps (every step in Algorithm 2, every c steps in
Algorithm 3's outer loop); the plan in force at step k is the newest one emitted at or
before k. The file stores only emitted plans:

    {role}_step   (K,)    step at which the plan was emitted
    {role}_start  (K,)    step of the plan's first point (x̄[0])
    {role}_offset (K+1,)  plan i is xyz[offset[i]:offset[i+1]]
    {role}_xyz    (M, 3)  float32 points
"""

from __future__ import annotations

import bisect
import os
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .agents.messages import TrajectoryMessage
from .errors import DmpcError
from .roles import ROLES

PLANS = "plans.npz"


def own_plan(outbox: list, info: dict | None = None) -> tuple[int, np.ndarray] | None:
    """(start step, points (n, 3)) of the plan an agent's step put out, or None.

    ``info["plan_xyz"]`` (with ``info["plan_start"]``) wins when an agent provides it (the
    UAV agents do, with their vertical plan's heights); otherwise the trajectory message the
    agent sends is its plan.
    """
    info = info or {}
    if "plan_xyz" in info:
        return int(info["plan_start"]), np.asarray(info["plan_xyz"], dtype=float)
    for message in outbox:
        if isinstance(message, TrajectoryMessage):
            xy = np.asarray(message.trajectory, dtype=float)[:, :2]
            return message.start_step, np.column_stack([xy, np.full(len(xy), np.nan)])
    return None


@dataclass
class PlanSeries:
    """The plans one agent emitted during a run (see the module docstring)."""

    step: list[int] = field(default_factory=list)
    start: list[int] = field(default_factory=list)
    points: list[np.ndarray] = field(default_factory=list)

    def add(self, step: int, start: int, points: np.ndarray) -> None:
        self.step.append(int(step))
        self.start.append(int(start))
        self.points.append(np.asarray(points, dtype=np.float32).reshape(-1, 3))

    def in_force(self, step: int) -> tuple[int, np.ndarray] | None:
        """(start step, points) of the newest plan emitted at or before ``step``."""
        i = bisect.bisect_right(self.step, step) - 1
        return None if i < 0 else (self.start[i], self.points[i])


def plans_in_force(plans: dict[str, PlanSeries] | None, step: int) -> dict:
    """{role: points} of the plans in force at ``step``."""
    found = {role: s.in_force(step) for role, s in (plans or {}).items()}
    return {role: plan[1] for role, plan in found.items() if plan is not None}


class PlanRecorder:
    """Collects both agents' plans step by step (the simulator's hook)."""

    def __init__(self):
        self.series = {role: PlanSeries() for role in ROLES}

    def record(self, role: str, step: int, plan: tuple[int, np.ndarray] | None) -> None:
        """The plan (own_plan's (start, points), or None: none emitted) of ``role`` at ``step``."""
        if plan is not None:
            self.series[role].add(step, *plan)

    def recorded(self) -> dict[str, PlanSeries] | None:
        """The series of the agents that emitted plans (None: neither did, e.g. Algorithm 1,
        whose messages are states and inputs)."""
        return {role: s for role, s in self.series.items() if s.step} or None


def write_plans(run_dir: str | Path, series: dict[str, PlanSeries]) -> Path:
    """Write ``plans.npz`` atomically (a temporary file renamed into place)."""
    path = Path(run_dir) / PLANS
    arrays = {}
    for role, s in series.items():
        sizes = [len(p) for p in s.points]
        arrays[f"{role}_step"] = np.asarray(s.step, dtype=np.int64)
        arrays[f"{role}_start"] = np.asarray(s.start, dtype=np.int64)
        arrays[f"{role}_offset"] = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        arrays[f"{role}_xyz"] = (np.concatenate(s.points) if s.points
                                 else np.zeros((0, 3))).astype(np.float32)
    tmp = path.with_name(f".{PLANS}.{os.getpid()}.tmp")
    try:
        with tmp.open("wb") as f:
            np.savez_compressed(f, **arrays)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def read_plans(run_dir: str | Path) -> dict[str, PlanSeries] | None:
    """The plans of a run directory, or None when it has no ``plans.npz`` (or no plan in it).

    A ``plans.npz`` that is damaged, holds neither agent's arrays, lacks one of an agent's four
    arrays or whose arrays disagree is an error naming the file: a file that claims to be the
    run's plans but is not must not export as "no plans recorded".
    """
    path = Path(run_dir) / PLANS
    if not path.is_file():
        return None
    try:
        with np.load(path) as data:
            series = _read_series(path, data)
    except (ValueError, KeyError, OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise DmpcError(f"{path}: not a plans file ({type(exc).__name__}: {exc})") from None
    return {role: s for role, s in series.items() if s.step} or None


def _read_series(path: Path, data) -> dict[str, PlanSeries]:
    names = set(data.files)
    present = [role for role in ROLES if any(n in names for n in _arrays(role))]
    if not present:
        raise DmpcError(f"{path}: not a plans file: none of the arrays "
                        f"{', '.join(n for role in ROLES for n in _arrays(role))}")
    missing = [n for role in present for n in _arrays(role) if n not in names]
    if missing:
        raise DmpcError(f"{path}: not a plans file: missing arrays {', '.join(missing)}")
    return {role: _series(path, data, role) for role in present}


def _arrays(role: str) -> tuple[str, ...]:
    return tuple(f"{role}_{name}" for name in ("step", "start", "offset", "xyz"))


def _series(path: Path, data, role: str) -> PlanSeries:
    step, start = data[f"{role}_step"], data[f"{role}_start"]
    offset, xyz = data[f"{role}_offset"], data[f"{role}_xyz"]
    consistent = (step.ndim == start.ndim == offset.ndim == 1 and xyz.ndim == 2
                  and xyz.shape[1] == 3 and len(start) == len(step) and len(offset) == len(step) + 1
                  and offset[0] == 0 and offset[-1] == len(xyz) and np.all(np.diff(offset) >= 0))
    if not consistent:
        raise DmpcError(f"{path}: not a plans file: {role}_step, {role}_start, {role}_offset and "
                        f"{role}_xyz disagree in shape (steps {step.shape}, starts {start.shape}, "
                        f"offsets {offset.shape}, points {xyz.shape})")
    points = [xyz[a:b] for a, b in zip(offset[:-1], offset[1:])]
    return PlanSeries(step.tolist(), start.tolist(), points)
