"""Draws: the spec's distributions sampled once per draw, shared by every algorithm and every
compared value (paired).

Draw i's values and its run seed come from ``SeedSequence(spec.seed).spawn(total)[i]``, so
run i is the same landing on any machine, with any number of workers, in any order.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
import copy
import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.stats import truncnorm

from ..config import Config
from ..config.overrides import parse_path
from ..errors import ConfigError
from .spec import CampaignSpec, Choice, Grid, Normal, Polar, SpecError, Uniform


Progress = Callable[[Sequence["RunTask"]], Iterable["RunTask"]]
"""Wraps an iteration over tasks (``tqdm``, or nothing)."""


@dataclass(frozen=True)
class Draw:
    """One point of the campaign's design, flown by every algorithm."""

    index: int
    """Draw number, 0-based: grid cell × runs + repetition."""
    values: dict[str, Any]
    """Config key path ──► drawn value (plain floats, ints, lists)."""
    seed: int
    """The run's ``seed`` (its message-loss and world random streams)."""
    derived: dict[str, float] = field(default_factory=dict)
    """Columns recorded beside the values: a polar key's ``KEY.speed`` and
    ``KEY.direction_deg`` as drawn."""

    def overrides(self, algorithm: str, compared: dict[str, Any] | None = None
                  ) -> dict[str, Any]:
        """What this draw changes in the base config for ``algorithm`` (and the compared
        value). A key inside another (``world.sea.current_mps`` in a whole ``world.sea``) is
        set after it, whatever order the spec lists them: it is never overwritten. Copies:
        setting the inner key must not write into the outer value (the spec's grid cell)."""
        values = sorted(self.values.items(), key=lambda kv: len(parse_path(kv[0])))
        return copy.deepcopy({"seed": self.seed, **dict(values), **(compared or {}),
                              "algorithm": algorithm})


@dataclass(frozen=True)
class RunTask:
    """One landing of a campaign: a draw flown by one algorithm (with one compared value)."""

    run_id: str
    algorithm: str
    draw: Draw
    compared: dict[str, Any] = field(default_factory=dict)
    """``{compared key: value}`` of this run; empty when the spec compares nothing."""

    def overrides(self) -> dict[str, Any]:
        return self.draw.overrides(self.algorithm, self.compared)


def run_id(algorithm: str, index: int, label: str = "") -> str:
    """``cascade-000017``; with a compared value labelled ``on``, ``cascade-on-000017``."""
    return f"{algorithm}-{label}-{index:06d}" if label else f"{algorithm}-{index:06d}"


def compared_cell(value: Any) -> Any:
    """A compared value as its column holds it (lists and mappings as JSON text)."""
    return json.dumps(value, sort_keys=True) if isinstance(value, (list, dict)) else value


def draw_at(spec: CampaignSpec, index: int) -> Draw:
    """Draw ``index`` alone: grid cell ``index // runs`` (the grid's full factorial, the last
    grid key fastest), its values from child ``index`` of ``SeedSequence(spec.seed)`` — the
    same child as ``spawn(total)[index]``, without spawning the others."""
    grid = spec.grid_keys
    digits = np.unravel_index(index // spec.runs, [len(spec.vary[k].grid) for k in grid]) \
        if grid else ()
    cell = [spec.vary[key].grid[int(d)] for key, d in zip(grid, digits)]
    child = np.random.SeedSequence(spec.seed, spawn_key=(index,))
    values_seq, seed_seq = child.spawn(2)
    rng = np.random.default_rng(values_seq)
    # Sampled in sorted key order: the same draws whatever order the YAML lists.
    drawn = {key: _sample(spec.vary[key], rng) for key in sorted(spec.vary) if key not in grid}
    derived = {}
    for key, value in drawn.items():
        if isinstance(value, PolarDraw):
            derived.update({f"{key}.speed": value.speed, f"{key}.direction_deg": value.direction})
            drawn[key] = value.vector
    values = {key: drawn[key] if key not in grid else cell[grid.index(key)] for key in spec.vary}
    return Draw(index, values, int(seed_seq.generate_state(1, np.uint64)[0]), derived)


def make_draws(spec: CampaignSpec) -> list[Draw]:
    """Every draw of the campaign: the grid's full factorial × ``runs`` random draws per cell."""
    return [draw_at(spec, i) for i in range(spec.cells * spec.runs)]


def make_tasks(spec: CampaignSpec, draws: list[Draw]) -> list[RunTask]:
    """(draw, algorithm, compared value) in a stable order: draw by draw, algorithms as
    listed, then the compared values as listed."""
    return [_task(spec, d, a, j) for d in draws for a in spec.algorithms
            for j in range(len(spec.compared_values))]


def _task(spec: CampaignSpec, draw: Draw, algorithm: str, j: int) -> RunTask:
    compared = {spec.compared_key: spec.compared_values[j]} if spec.compare else {}
    return RunTask(run_id(algorithm, draw.index, spec.compared_labels[j]), algorithm, draw,
                   compared)


class Tasks(Sequence[RunTask]):
    """The campaign's tasks ``start:stop`` in :func:`make_tasks` order, each made when asked
    for: a million-run spec costs nothing until its runs are checked or flown."""

    def __init__(self, spec: CampaignSpec, start: int = 0, stop: int | None = None):
        self.per_draw = len(spec.algorithms) * len(spec.compared_values)
        total = spec.cells * spec.runs * self.per_draw
        self.spec = spec
        self.stop = total if stop is None else min(stop, total)
        self.start = min(start, self.stop)
        self._last: Draw | None = None  # the algorithms of one draw follow each other

    def __len__(self) -> int:
        return self.stop - self.start

    def __getitem__(self, k):
        if isinstance(k, slice):
            first, last, step = k.indices(len(self))
            if step != 1:
                return [self[i] for i in range(first, last, step)]
            return Tasks(self.spec, self.start + first, self.start + max(first, last))
        if not -len(self) <= k < len(self):
            raise IndexError(k)
        index, a, j = self._position(self.start + k % len(self))
        if self._last is None or self._last.index != index:
            self._last = draw_at(self.spec, index)
        return _task(self.spec, self._last, self.spec.algorithms[a], j)

    def _position(self, k: int) -> tuple[int, int, int]:
        """(draw, algorithm, compared value) indices of the spec's task ``k``."""
        index, rest = divmod(k, self.per_draw)
        return (index, *divmod(rest, len(self.spec.compared_values)))

    def run_id_at(self, k: int) -> str:
        """Task ``k``'s run id, without drawing it."""
        index, a, j = self._position(self.start + k)
        return run_id(self.spec.algorithms[a], index, self.spec.compared_labels[j])

    def find(self, run: str) -> RunTask | None:
        """The task of run id ``run`` (``cascade-000017``, ``cascade-on-000017``), or None."""
        algorithm, _, rest = run.partition("-")
        label, _, number = rest.rpartition("-")
        labels = self.spec.compared_labels
        if algorithm not in self.spec.algorithms or not number.isdigit() or label not in labels:
            return None
        k = (int(number) * self.per_draw + self.spec.algorithms.index(algorithm)
             * len(labels) + labels.index(label)) - self.start
        return self[k] if 0 <= k < len(self) and self.run_id_at(k) == run else None


@dataclass(frozen=True)
class PolarDraw:
    """A polar key's draw: its length and direction, and the vector they make."""

    speed: float
    direction: float
    """Degrees, counter-clockwise from +x."""

    @property
    def vector(self) -> list[float]:
        angle = math.radians(self.direction)
        return [self.speed * math.cos(angle), self.speed * math.sin(angle)]


def _sample(dist, rng: np.random.Generator) -> Any:
    if isinstance(dist, Uniform):
        low, high = dist.uniform
        value = rng.uniform(np.asarray(low, float), np.asarray(high, float))
        return value.tolist() if isinstance(low, list) else float(value)
    if isinstance(dist, Normal):
        n = dist.normal
        a, b = (n.low - n.mean) / n.std, (n.high - n.mean) / n.std
        return float(truncnorm.rvs(a, b, loc=n.mean, scale=n.std, random_state=rng))
    if isinstance(dist, Choice):
        return dist.choice[int(rng.integers(len(dist.choice)))]
    if isinstance(dist, Polar):
        (s0, s1), (d0, d1) = dist.polar.speed, dist.polar.direction_deg
        return PolarDraw(float(rng.uniform(s0, s1)), float(rng.uniform(d0, d1)))
    raise TypeError(f"not a sampled distribution: {dist!r}")  # Grid is enumerated, not drawn


def config_for(base: Config, task: RunTask) -> Config:
    """The validated config of one run (``ConfigError`` naming the key on a bad draw)."""
    return base.with_overrides(task.overrides())


def validate_draws(base: Config, tasks: Sequence[RunTask],
                   progress: Progress = lambda tasks: tasks) -> None:
    """Every run's config, checked before any run starts; the first bad draw is the error.
    ``progress`` wraps the iteration (a progress bar: a big campaign takes minutes)."""
    for task in progress(tasks):
        try:
            config_for(base, task)
        except ConfigError as exc:
            shown = ", ".join(f"{k}={v!r}" for k, v in task.draw.values.items())
            with_value = "".join(f" with {k}={v!r}" for k, v in task.compared.items())
            raise SpecError(f"draw {task.draw.index} ({shown or 'no varied keys'}) "
                            f"for {task.algorithm}{with_value}: {exc}") from None


def check_compared(base: Config, spec: CampaignSpec) -> None:
    """Each compared value, built into the config of the first draw (first algorithm): a key
    or value the config refuses is named as the spec's, before any draw is checked."""
    if not spec.compare:
        return
    key, draw = spec.compared_key, draw_at(spec, 0)
    for j, value in enumerate(spec.compared_values):
        try:
            config_for(base, _task(spec, draw, spec.algorithms[0], j))
        except ConfigError as exc:
            raise SpecError(f"compare.{key}: value {value!r} makes an invalid config on draw "
                            f"0: {exc}") from None


__all__ = ["Draw", "Grid", "Progress", "RunTask", "Tasks", "check_compared", "compared_cell",
           "config_for", "draw_at", "make_draws", "make_tasks", "validate_draws"]
