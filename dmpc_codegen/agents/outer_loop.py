"""The cascade's outer problems, solved concurrently with the inner loop (Algorithm 3)."""

from __future__ import annotations

import time
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Callable


class OuterLoop:
    """Runs one outer job at a time in a worker thread; its result is due c steps later.

    In simulation (``realtime=False``) the result is always used exactly c steps after the
    start, so runs are deterministic; its compute time is still checked against the c·T_s
    budget and overruns are counted. In real time a result that is not ready when due is
    counted as a miss and dropped: the previous reference is kept (shifted).
    """

    def __init__(self, job: Callable, period: int, sample_time: float, realtime: bool):
        self.job = job
        self.period = period
        self.budget_s = period * sample_time
        self.realtime = realtime
        self.executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="outer")
        self.pending: tuple[Future, int] | None = None
        self.budget_misses = 0
        self.compute_s: list[float] = []

    def _timed(self, *args):
        start = time.perf_counter()
        result = self.job(*args)
        return result, time.perf_counter() - start

    def submit(self, due_step: int, *args) -> None:
        """Start the outer job; skipped while the previous one is still running."""
        if self.pending is None:
            self.pending = (self.executor.submit(self._timed, *args), due_step)

    def collect(self, step: int):
        """The result due at ``step``, or None (nothing due, or missed in real time)."""
        if self.pending is None or step < self.pending[1]:
            return None
        future, _ = self.pending
        if self.realtime and not future.done():
            self.budget_misses += 1
            return None
        self.pending = None
        result, elapsed = future.result()
        self.compute_s.append(elapsed)
        if elapsed > self.budget_s:
            self.budget_misses += 1
            if self.realtime:
                return None
        return result

    def close(self) -> None:
        self.executor.shutdown(wait=True)
