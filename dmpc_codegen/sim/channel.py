"""The simulated channel, one per direction: dropout windows, Bernoulli loss, fixed delay."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import CommsParams
from ..dropouts import config_windows, in_window


@dataclass
class ChannelCounters:
    sent: int = 0
    lost: int = 0
    delivered: int = 0
    in_flight_at_end: int = 0
    """Of ``lost``: sent before the last step but still queued when the run ended."""


class SimulatedChannel:
    """Messages sent at step k arrive at step k + 1 + delay_steps, unless lost.

    A message sent inside a dropout window is lost (nothing goes either way), otherwise it is
    lost with probability ``loss_probability``. One random draw per message keeps runs with
    the same seed identical whatever the probability.
    """

    def __init__(self, comms: CommsParams, sample_time: float, rng: np.random.Generator):
        self.comms = comms
        self.sample_time = sample_time
        self.rng = rng
        self.queue: list[tuple[int, int, int, object]] = []
        """(due step, sequence number, sent step, message)"""
        self.counters = ChannelCounters()
        self.windows = config_windows(comms.dropouts)

    def in_dropout(self, step: int) -> bool:
        return in_window(step, self.sample_time, self.windows)

    def send(self, message, step: int) -> bool:
        self.counters.sent += 1
        draw = self.rng.random()
        if self.in_dropout(step) or draw < self.comms.loss_probability:
            self.counters.lost += 1
            return False
        self.queue.append((step + 1 + self.comms.delay_steps, self.counters.sent, step, message))
        return True

    def receive(self, step: int) -> list:
        """Every message due by ``step``, oldest first."""
        due = sorted((m for m in self.queue if m[0] <= step), key=lambda m: (m[0], m[1]))
        self.queue = [m for m in self.queue if m[0] > step]
        self.counters.delivered += len(due)
        return [m[3] for m in due]

    def close(self, last_step: int) -> None:
        """End of the run after step ``last_step``: a message still in flight was never
        delivered, so it is lost, unless it was sent in that last step (no step followed for
        it to arrive in, whatever the delay)."""
        undelivered = sum(1 for m in self.queue if m[2] < last_step)
        self.counters.lost += undelivered
        self.counters.in_flight_at_end += undelivered
        self.queue = []
