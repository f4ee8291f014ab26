"""Draws: the spec's distributions sampled once per draw, shared by every algorithm (paired).

Draw i's values and its run seed come from ``SeedSequence(spec.seed).spawn(total)[i]``, so
run i is the same landing on any machine, with any number of workers, in any order.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.stats import truncnorm

from ..config import Config
from ..errors import ConfigError
from .spec import CampaignSpec, Choice, Grid, Normal, SpecError, Uniform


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

    def overrides(self, algorithm: str) -> dict[str, Any]:
        """What this draw changes in the base config for ``algorithm``."""
        return {"seed": self.seed, **self.values, "algorithm": algorithm}


@dataclass(frozen=True)
class RunTask:
    """One landing of a campaign: a draw flown by one algorithm."""

    run_id: str
    algorithm: str
    draw: Draw


def run_id(algorithm: str, index: int) -> str:
    return f"{algorithm}-{index:06d}"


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
    values = {key: drawn[key] if key not in grid else cell[grid.index(key)] for key in spec.vary}
    return Draw(index, values, int(seed_seq.generate_state(1, np.uint64)[0]))


def make_draws(spec: CampaignSpec) -> list[Draw]:
    """Every draw of the campaign: the grid's full factorial × ``runs`` random draws per cell."""
    return [draw_at(spec, i) for i in range(spec.cells * spec.runs)]


def make_tasks(spec: CampaignSpec, draws: list[Draw]) -> list[RunTask]:
    """(draw, algorithm) pairs in a stable order: draw by draw, algorithms as listed."""
    return [RunTask(run_id(a, d.index), a, d) for d in draws for a in spec.algorithms]


class Tasks(Sequence[RunTask]):
    """The campaign's tasks ``start:stop`` in :func:`make_tasks` order, each made when asked
    for: a million-run spec costs nothing until its runs are checked or flown."""

    def __init__(self, spec: CampaignSpec, start: int = 0, stop: int | None = None):
        total = spec.cells * spec.runs * len(spec.algorithms)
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
        index, a = divmod(self.start + k % len(self), len(self.spec.algorithms))
        if self._last is None or self._last.index != index:
            self._last = draw_at(self.spec, index)
        algorithm = self.spec.algorithms[a]
        return RunTask(run_id(algorithm, index), algorithm, self._last)

    def run_id_at(self, k: int) -> str:
        """Task ``k``'s run id, without drawing it."""
        index, a = divmod(self.start + k, len(self.spec.algorithms))
        return run_id(self.spec.algorithms[a], index)

    def find(self, run: str) -> RunTask | None:
        """The task of run id ``run`` (``cascade-000017``), or None."""
        algorithm, _, number = run.rpartition("-")
        if algorithm not in self.spec.algorithms or not number.isdigit():
            return None
        k = int(number) * len(self.spec.algorithms) + self.spec.algorithms.index(algorithm)
        k -= self.start
        return self[k] if 0 <= k < len(self) and self.run_id_at(k) == run else None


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
    raise TypeError(f"not a sampled distribution: {dist!r}")  # Grid is enumerated, not drawn


def config_for(base: Config, task: RunTask) -> Config:
    """The validated config of one run (``ConfigError`` naming the key on a bad draw)."""
    return base.with_overrides(task.draw.overrides(task.algorithm))


def validate_draws(base: Config, tasks: Sequence[RunTask],
                   progress: Progress = lambda tasks: tasks) -> None:
    """Every run's config, checked before any run starts; the first bad draw is the error.
    ``progress`` wraps the iteration (a progress bar: a big campaign takes minutes)."""
    for task in progress(tasks):
        try:
            config_for(base, task)
        except ConfigError as exc:
            shown = ", ".join(f"{k}={v!r}" for k, v in task.draw.values.items())
            raise SpecError(f"draw {task.draw.index} ({shown or 'no varied keys'}) "
                            f"for {task.algorithm}: {exc}") from None


__all__ = ["Draw", "Grid", "Progress", "RunTask", "Tasks", "config_for", "draw_at", "make_draws",
           "make_tasks", "validate_draws"]
