"""A fake clock under which threads take turns: deployed agents run deterministically, fast.

Exactly one of the threads runs at a time. ``sleep(d)`` is the only way time passes: the
sleeping thread's wake-up is now + d, and the thread with the earliest wake-up runs next
(ties: the one started first), the clock jumping to its wake-up. Two ``AgentRunner`` loops
given ``clock=clock, sleep=clock.sleep`` thus step in a fixed order, each tick taking no time.
"""

from __future__ import annotations

import math
import threading


class LockstepClock:
    def __init__(self, start: float = 1000.0):
        self.now = start
        self._cond = threading.Condition()
        self._wake: dict[int, float] = {}
        self._running: int | None = None
        self._local = threading.local()

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        me = self._local.index
        with self._cond:
            # At least one representable tick: now + tiny == now would never advance.
            self._wake[me] = max(self.now + seconds, math.nextafter(self.now, math.inf))
            self._next()
            self._cond.wait_for(lambda: self._running == me)

    def _next(self) -> None:
        self._running = min(self._wake, key=lambda i: (self._wake[i], i)) if self._wake else None
        if self._running is not None:
            self.now = max(self.now, self._wake.pop(self._running))
        self._cond.notify_all()

    def run(self, functions, timeout_s: float = 300.0) -> list:
        """Run each function in its own thread, in turns; their results (or exceptions)."""
        results: list = [None] * len(functions)

        def body(i, function):
            self._local.index = i
            with self._cond:
                self._cond.wait_for(lambda: self._running == i)
            try:
                results[i] = function()
            except BaseException as exc:  # returned to the caller, with the others' results
                results[i] = exc
            finally:
                with self._cond:
                    self._next()

        threads = [threading.Thread(target=body, args=(i, f), daemon=True)
                   for i, f in enumerate(functions)]
        with self._cond:
            self._wake = {i: self.now for i in range(len(functions))}
            self._next()
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(timeout_s)
        assert not any(t.is_alive() for t in threads), "a thread did not finish in lock-step"
        return results
