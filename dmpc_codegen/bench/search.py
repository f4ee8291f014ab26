"""The largest horizon meeting a criterion: exponential bracketing, then bisection.

Pure logic: ``meets(N) -> bool`` is the (expensive, noisy) measurement. Iteration time grows
with N, so the criterion is treated as monotone: true up to some N*, false above.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from collections.abc import Callable


@dataclass
class SearchResult:
    max_n: int | None
    """Largest N found to meet the criterion (None: not even the floor does)."""
    evaluations: list[tuple[int, bool]] = field(default_factory=list)
    capped: bool = False
    """The cap itself met the criterion: the true maximum may be larger."""
    budget_exhausted: bool = False
    """The time budget ran out before the bracket was narrowed to the tolerance."""
    bracket: tuple[int | None, int | None] = (None, None)
    """(largest N that met the criterion, smallest N above it that did not)."""


def find_max_horizon(meets: Callable[[int], bool], start: int = 50, floor: int = 2,
                     cap: int = 100_000, tolerance: float = 0.02,
                     budget_s: float | None = None,
                     clock: Callable[[], float] = time.monotonic) -> SearchResult:
    """Largest N in [floor, cap] with ``meets(N)``, to within ``tolerance`` (relative).

    Doubles N from ``start`` until the criterion fails (or halves it until it holds), then
    bisects the bracket until hi − lo ≤ max(1, tolerance·lo). Each N is evaluated at most
    once. With ``budget_s`` no new evaluation starts once that much time has passed; the best
    N found so far is returned, flagged ``budget_exhausted``.
    """
    if floor < 1 or cap < floor:
        raise ValueError(f"need 1 <= floor <= cap, got floor={floor}, cap={cap}")
    search = _Search(meets, budget_s, clock)
    lo, hi = search.bracket(min(max(start, floor), cap), floor, cap)
    if lo is not None and hi is not None:
        lo, hi = search.bisect(lo, hi, tolerance)
    search.result.max_n = lo
    search.result.bracket = (lo, hi)
    return search.result


class _Search:
    """The state of one search: memoized evaluations, the time budget, the result so far."""

    def __init__(self, meets: Callable[[int], bool], budget_s: float | None,
                 clock: Callable[[], float]):
        self.meets, self.budget_s, self.clock = meets, budget_s, clock
        self.began = clock()
        self.result = SearchResult(None)
        self.seen: dict[int, bool] = {}

    def out_of_time(self) -> bool:
        if self.budget_s is not None and self.clock() - self.began >= self.budget_s:
            self.result.budget_exhausted = True
            return True
        return False

    def evaluate(self, n: int) -> bool:
        if n not in self.seen:
            self.seen[n] = bool(self.meets(n))
            self.result.evaluations.append((n, self.seen[n]))
        return self.seen[n]

    def bracket(self, n: int, floor: int, cap: int) -> tuple[int | None, int | None]:
        """(lo, hi): doubling up from a passing n, or halving down from a failing one."""
        if not self.evaluate(n):
            return self._halve(n, floor)
        lo, hi = n, None
        while hi is None and not self.out_of_time():
            if lo >= cap:
                self.result.capped = True
                break
            n = min(2 * lo, cap)
            lo, hi = (n, None) if self.evaluate(n) else (lo, n)
        return lo, hi

    def _halve(self, hi: int, floor: int) -> tuple[int | None, int]:
        lo = None
        while lo is None and hi > floor and not self.out_of_time():
            n = max(hi // 2, floor)
            lo, hi = (n, hi) if self.evaluate(n) else (None, n)
        return lo, hi

    def bisect(self, lo: int, hi: int, tolerance: float) -> tuple[int, int]:
        while hi - lo > max(1, tolerance * lo) and not self.out_of_time():
            mid = (lo + hi) // 2
            lo, hi = (mid, hi) if self.evaluate(mid) else (lo, mid)
        return lo, hi
