"""A USV autopilot's own attitude and heave as deck samples (``landing.deck: predicted``).

A boat's autopilot streams ATTITUDE (roll, pitch and their rates, body FRD) and
LOCAL_POSITION_NED (z, vz down) of its IMU: that is a measurement of the deck. With the pad at
the lever arm r_pad = (x_p, y_p, z_p) from it (body frame x forward, y left, z up: the
world's ``world.sea.pad_lever_arm_m``) the pad is where the world's sea puts it
(:mod:`dmpc_codegen.world.sea`, small angles), relative to its rest height ``deck_height_m``
over the local origin (the UAV's ``--deck-height``):

    φ = roll,  θ = −pitch  (positive lifting the left side, positive bow-down)
    z_pad = −z − deck_height + z_p − x_p θ + y_p φ,   ż_pad = −vz − x_p θ̇ + y_p φ̇

A sample is one LOCAL_POSITION_NED paired with the ATTITUDE nearest its instant (within half
a deck period on the autopilot's clock; the attitude is carried to the position's instant with
its rates); a position for which none arrives is dropped (an autopilot may bunch several of
each message into one burst, so the last few of each wait for their partner). Like the state
(:mod:`.plausibility`), every value is checked before use: finite; roll and pitch within
:data:`MAX_TILT_RAD` and their rates within :data:`MAX_RATE_RADPS`; pad height and speed
within the project's bounds; continuous (the pad height, and the attitude, moving no faster
than believable between samples); each newer than the last delivered. A refused one is
counted by reason and dropped — the predictor then sees a missed sample. The link has already
checked the origin (the locked autopilot only).

Times: the autopilot's ``time_boot_ms`` mapped to the run's clock (step k at k·T_s) once, at
the first delivery, from the least-delayed message seen (a message cannot arrive before
it was sent). Samples that arrive while the agent waits for its peer are kept (the newest
``history`` of them) and delivered before step 0, once the start is agreed
(:meth:`AutopilotDeck.backlog`, the runner's wait), or at step 0: the deck history of a
deployed USV is the time its agent has been running.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..estimation.deck import DeckMeasurement
from ..world.sea import pad_motion
from .plausibility import ContinuityGate, format_values

MAX_TILT_RAD = math.radians(45.0)
"""Largest believable roll or pitch of a USV carrying a landing pad (beyond it, the boat is
capsizing or the estimate is wrong: either way no deck to land on)."""
MAX_RATE_RADPS = math.radians(200.0)
"""Largest believable roll or pitch rate."""
ATTITUDE_RATE_RADPS = math.radians(300.0)
"""How fast roll or pitch may move between samples (the rate bound, with room for noise)."""
ATTITUDE_SLACK_RAD = math.radians(5.0)
PAIRING_QUEUE = 16
"""Unpaired positions and attitudes kept (a burst of a few control steps' worth at 50 Hz)."""


@dataclass
class _Sample:
    boot_ms: int
    values: np.ndarray


class AutopilotDeck:
    """Deck samples (:class:`DeckMeasurement`) from a USV autopilot's messages; a refused
    message is passed to ``reject(what, detail)`` (the bridge's counters)."""

    def __init__(self, lever_arm_m, deck_height_m: float, rate_hz: float, history: int,
                 reject: Callable[[str, str], None]):
        self.lever_arm = np.asarray(lever_arm_m, dtype=float)
        self.deck_height_m = float(deck_height_m)
        self.half_period_ms = 500.0 / rate_hz
        self.reject = reject
        self.delivered = 0
        self._positions: deque[_Sample] = deque(maxlen=PAIRING_QUEUE)
        self._attitudes: deque[_Sample] = deque(maxlen=PAIRING_QUEUE)
        self._height_gate = ContinuityGate(1)
        self._attitude_gate = ContinuityGate(2, max_position_m=MAX_TILT_RAD,
                                             max_speed_mps=MAX_RATE_RADPS,
                                             max_rate_mps=ATTITUDE_RATE_RADPS,
                                             slack_m=ATTITUDE_SLACK_RAD)
        self._pending: deque = deque(maxlen=history)
        """(boot_ms, pad values) not yet delivered, oldest first."""
        self._lag_s = math.inf
        """min(receipt − time_boot_ms): the autopilot's clock on the agent's."""
        self.run_offset_s: float | None = None
        """Run time minus the autopilot's boot time (s), fixed at the first step."""
        self._last_ms: int | None = None

    def position(self, boot_ms: int, z: float, vz: float, now: float) -> None:
        """An accepted LOCAL_POSITION_NED's z and vz (NED, m and m/s)."""
        self._note_time(boot_ms, now)
        self._positions.append(_Sample(int(boot_ms), np.array([z, vz], dtype=float)))
        self._pair(now)

    def attitude(self, msg, now: float) -> None:
        """An ATTITUDE message (rad, rad/s, body FRD); refused when implausible."""
        values = [msg.roll, msg.pitch, msg.rollspeed, msg.pitchspeed]
        why = self._attitude_gate.check(values, msg.time_boot_ms, now)
        if why is not None:
            self.reject(f"ATTITUDE: {why}", format_values(values))
            return
        self._note_time(msg.time_boot_ms, now)
        self._attitudes.append(_Sample(int(msg.time_boot_ms), np.array(values, dtype=float)))
        self._pair(now)

    def _note_time(self, boot_ms: int, now: float) -> None:
        self._lag_s = min(self._lag_s, now - boot_ms / 1000.0)

    def _pair(self, now: float) -> None:
        """Each waiting position with the attitude of its instant, oldest first; a position
        no attitude can pair with any more (a newer one arrived past it) is dropped."""
        while self._positions and self._attitudes:
            p = self._positions[0]
            a = min(self._attitudes, key=lambda a: abs(a.boot_ms - p.boot_ms))
            if abs(a.boot_ms - p.boot_ms) <= self.half_period_ms:
                self._positions.popleft()
                self._emit(p, a, now)
            elif self._attitudes[-1].boot_ms > p.boot_ms + self.half_period_ms:
                self._positions.popleft()
            else:
                return

    def _emit(self, p: _Sample, a: _Sample, now: float) -> None:
        """The pad of position ``p`` and attitude ``a``, checked, queued for the agent."""
        dt = (p.boot_ms - a.boot_ms) / 1000.0
        roll, pitch_frd, roll_rate, pitch_rate_frd = a.values
        phi, theta = roll + roll_rate * dt, -(pitch_frd + pitch_rate_frd * dt)
        phi_dot, theta_dot = roll_rate, -pitch_rate_frd
        z, vz = p.values
        pad = np.array([*pad_motion(self.lever_arm, -z - self.deck_height_m, -vz, phi, phi_dot,
                                    theta, theta_dot), phi, theta])
        if (why := self._height_gate.check(pad[:2], p.boot_ms, now)) is not None:
            self.reject(f"deck: {why}", format_values(pad))
        elif self._last_ms is not None and p.boot_ms <= self._last_ms:
            self.reject("deck: not newer", f"time_boot_ms {p.boot_ms}")
        else:
            self._last_ms = p.boot_ms
            self._pending.append((p.boot_ms, pad))

    def take(self, step: int, sample_time: float, now: float) -> tuple[DeckMeasurement, ...]:
        """The samples not delivered yet, on the run's clock (step ``step`` read at ``now``)."""
        return self.backlog(step * sample_time, now)

    def backlog(self, run_time: float, now: float,
                limit: int | None = None) -> tuple[DeckMeasurement, ...]:
        """The oldest ``limit`` samples not delivered yet, on the run's clock (``now`` on the
        link's clock is ``run_time`` on the run's; before step 0 it is negative)."""
        if not self._pending:
            return ()
        if self.run_offset_s is None:
            self.run_offset_s = run_time - now + self._lag_s
        count = len(self._pending) if limit is None else min(limit, len(self._pending))
        samples = tuple(DeckMeasurement(ms / 1000.0 + self.run_offset_s, *map(float, v))
                        for ms, v in (self._pending.popleft() for _ in range(count)))
        self.delivered += len(samples)
        return samples
