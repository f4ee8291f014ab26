"""The largest horizon meeting a criterion: exponential bracketing, then bisection.

Pure logic: ``meets(N) -> bool`` is the (expensive, noisy) measurement. Iteration time grows
with N, so the criterion is treated as monotone: true up to some N*, false above.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable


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
    began = clock()
    result = SearchResult(None)
    seen: dict[int, bool] = {}

    def out_of_time() -> bool:
        if budget_s is not None and clock() - began >= budget_s:
            result.budget_exhausted = True
            return True
        return False

    def evaluate(n: int) -> bool:
        if n not in seen:
            seen[n] = bool(meets(n))
            result.evaluations.append((n, seen[n]))
        return seen[n]

    lo = hi = None
    n = min(max(start, floor), cap)
    if evaluate(n):
        lo = n
        while hi is None and not out_of_time():
            if lo >= cap:
                result.capped = True
                break
            n = min(2 * lo, cap)
            if evaluate(n):
                lo = n
            else:
                hi = n
    else:
        hi = n
        while lo is None and hi > floor and not out_of_time():
            n = max(hi // 2, floor)
            if evaluate(n):
                lo = n
            else:
                hi = n
    if lo is not None and hi is not None:
        while hi - lo > max(1, tolerance * lo) and not out_of_time():
            mid = (lo + hi) // 2
            if evaluate(mid):
                lo = mid
            else:
                hi = mid
    result.max_n = lo
    result.bracket = (lo, hi)
    return result
