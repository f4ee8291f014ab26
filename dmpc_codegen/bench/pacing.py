"""Real-time pacing of a simulated landing: each iteration starts T_s after the previous one.

The cascade's outer problems run in a worker thread whose result is used c steps later; run
back to back, the inner loop would wait for it and time the wait. Paced, the outer thread
has the wall time it has on a vehicle. An overrun starts the next iteration at once (no
catch-up).
"""

from __future__ import annotations

import time


class Pacer:
    """Called after each step with the step's compute time (s): sleeps until T_s is up."""

    def __init__(self, sample_time: float):
        self.sample_time = sample_time
        self.next_start: float | None = None

    def __call__(self, step_compute_s: float) -> None:
        now = time.perf_counter()
        if self.next_start is None:
            self.next_start = now - step_compute_s
        self.next_start += self.sample_time
        if self.next_start > now:
            time.sleep(self.next_start - now)
        else:
            self.next_start = now
