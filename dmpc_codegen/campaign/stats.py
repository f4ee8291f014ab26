"""The statistics of a campaign report: Wilson intervals and McNemar's exact paired test."""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.stats import binomtest

Z95 = 1.959963984540054
"""Two-sided 95 % standard-normal quantile."""


@dataclass(frozen=True)
class Rate:
    """k of n runs, with the Wilson score interval [low, high]."""

    k: int
    n: int
    low: float
    high: float

    @property
    def value(self) -> float:
        return self.k / self.n if self.n else math.nan

    def __str__(self) -> str:
        if not self.n:
            return "– (0 runs)"
        return f"{100 * self.value:.1f} % [{100 * self.low:.1f}, {100 * self.high:.1f}] ({self.k}/{self.n})"


def wilson(k: int, n: int, z: float = Z95) -> Rate:
    """Wilson score interval of a binomial proportion k/n (Wilson 1927)."""
    if n == 0:
        return Rate(0, 0, math.nan, math.nan)
    p = k / n
    denominator = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z / denominator * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # At k = 0 and k = n the bounds are exactly 0 and 1; rounding must not move them inside p.
    low = 0.0 if k == 0 else max(0.0, centre - half)
    high = 1.0 if k == n else min(1.0, centre + half)
    return Rate(k, n, low, high)


@dataclass(frozen=True)
class Paired:
    """McNemar's exact test on paired binary outcomes of algorithms A and B on the same draws."""

    only_a: int
    """Draws where A had the outcome and B did not (b in McNemar's table)."""
    only_b: int
    """Draws where B had the outcome and A did not (c)."""
    both: int
    neither: int
    p_value: float


def mcnemar_exact(a: list[bool], b: list[bool]) -> Paired:
    """Two-sided exact McNemar test: the discordant pairs against Binomial(b + c, ½)."""
    only_a = sum(x and not y for x, y in zip(a, b))
    only_b = sum(y and not x for x, y in zip(a, b))
    both = sum(x and y for x, y in zip(a, b))
    discordant = only_a + only_b
    p = binomtest(min(only_a, only_b), discordant, 0.5).pvalue if discordant else 1.0
    return Paired(only_a, only_b, both, len(a) - discordant - both, float(p))
