"""Draws: the spec's distributions sampled once per draw, shared by every algorithm (paired).

Draw i's values and its run seed come from ``SeedSequence(spec.seed).spawn(total)[i]``, so
run i is the same landing on any machine, with any number of workers, in any order.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.stats import truncnorm

from ..config import Config
from ..errors import ConfigError
from .spec import CampaignSpec, Choice, Grid, Normal, SpecError, Uniform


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


def make_draws(spec: CampaignSpec) -> list[Draw]:
    """Every draw of the campaign: the grid's full factorial × ``runs`` random draws per cell."""
    grid = spec.grid_keys
    cells = list(itertools.product(*(spec.vary[key].grid for key in grid)))
    children = np.random.SeedSequence(spec.seed).spawn(len(cells) * spec.runs)
    draws = []
    for c, cell in enumerate(cells):
        for j in range(spec.runs):
            index = c * spec.runs + j
            values_seq, seed_seq = children[index].spawn(2)
            rng = np.random.default_rng(values_seq)
            # Sampled in sorted key order: the same draws whatever order the YAML lists.
            drawn = {key: _sample(spec.vary[key], rng) for key in sorted(spec.vary)
                     if key not in grid}
            values = {key: drawn[key] if key not in grid else cell[grid.index(key)]
                      for key in spec.vary}
            draws.append(Draw(index, values, int(seed_seq.generate_state(1, np.uint64)[0])))
    return draws


def make_tasks(spec: CampaignSpec, draws: list[Draw]) -> list[RunTask]:
    """(draw, algorithm) pairs in a stable order: draw by draw, algorithms as listed."""
    return [RunTask(run_id(a, d.index), a, d) for d in draws for a in spec.algorithms]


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


def validate_draws(base: Config, tasks: list[RunTask]) -> None:
    """Every run's config, checked before any run starts; the first bad draw is the error."""
    for task in tasks:
        try:
            config_for(base, task)
        except ConfigError as exc:
            shown = ", ".join(f"{k}={v!r}" for k, v in task.draw.values.items())
            raise SpecError(f"draw {task.draw.index} ({shown or 'no varied keys'}) "
                            f"for {task.algorithm}: {exc}") from None


__all__ = ["Draw", "Grid", "RunTask", "config_for", "make_draws", "make_tasks", "validate_draws"]
