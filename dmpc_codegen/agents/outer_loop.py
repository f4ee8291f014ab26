"""The cascade's outer problems, solved concurrently with the inner loop (Algorithm 3)."""

from __future__ import annotations

import time
from concurrent.futures import Future, ThreadPoolExecutor
from collections.abc import Callable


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
        self.running: Future | None = None
        """The last job started; in real time it may outlive its due step (abandoned)."""
        self.budget_misses = 0
        self.compute_s: list[float] = []

    def _timed(self, *args):
        start = time.perf_counter()
        result = self.job(*args)
        return result, time.perf_counter() - start

    def submit(self, due_step: int, *args) -> None:
        """Start the outer job; skipped while the previous one is still running."""
        if self.pending is None and (self.running is None or self.running.done()):
            self.running = self.executor.submit(self._timed, *args)
            self.pending = (self.running, due_step)

    def collect(self, step: int):
        """The result due at ``step``, or None (nothing due, or missed in real time)."""
        if self.pending is None or step < self.pending[1]:
            return None
        future, _ = self.pending
        self.pending = None
        if self.realtime and not future.done():
            self.budget_misses += 1  # abandoned: its result will never be used
            return None
        result, elapsed = future.result()
        self.compute_s.append(elapsed)
        if elapsed > self.budget_s:
            self.budget_misses += 1
            if self.realtime:
                return None
        return result

    def close(self) -> None:
        self.executor.shutdown(wait=True)
