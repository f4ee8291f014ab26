"""What the bridge accepts from the autopilot as the vehicle's state: finite, in range, and
continuous.

A fix is refused (and counted by reason) when an entry is not finite, a position beyond the
project's bound on positions or a velocity beyond its bound on speeds (the bounds of the
configs' initial states, ``config.fields``), or when a position is further from the last
accepted fix than the speed bound allows in the time since the previous fix, accepted or not
(the autopilot's ``time_boot_ms``, at most the time between their receipt plus ``max_gap_s``:
a lying clock cannot stretch it) at ``max_rate_mps``, a believable vehicle speed. Refused
fixes leave the last accepted one in place, and a
stream of them never re-anchors it (each is judged over one fix period, not over the time
since the last good fix), so it ages into the bridge's stale-position fail-safe. The jump rule
is what makes a touchdown need a plausible history: a height cannot go from 7 m to the pad in
one fix.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config.fields import MAX_POSITION_M, MAX_SPEED_MS

JUMP_SLACK_M = 1.0
"""Position change allowed beyond speed × time (an estimator's reset-free noise)."""
PLAUSIBLE_RATE_MPS = 20.0
"""Fastest believable motion of a position between fixes (m/s, per axis): far beyond what a
landing UAV or a USV does (the configs' speed limits are ≤ 5 m/s), far below the 100 m/s
bound on a reported velocity — a one-fix jump from 7 m to the pad needs 280 m/s at 40 Hz."""
CLOCK_JITTER_S = 0.1
"""How much longer than their receipt gap two fixes may be apart on the autopilot's clock
(link jitter bunches and spreads messages); a lying clock cannot claim more."""


class Reject:
    """Reasons a value from the autopilot is refused (the keys of the bridge's counters)."""

    NON_FINITE = "non_finite"
    OUT_OF_RANGE = "out_of_range"
    JUMP = "jump"


def count_rejection(counts: dict[str, int], log: list[str], what: str, detail: str) -> None:
    """Count one refused message under ``what``; log the first of each kind only (a 40 Hz
    stream of them keeps the log short)."""
    if what not in counts:
        log.append(f"rejected {what}: {detail}")
    counts[what] = counts.get(what, 0) + 1


@dataclass
class ContinuityGate:
    """Accepts a stream of samples ``[positions..., velocities...]`` (m, m/s) that stay finite,
    in range and continuous; ``n_positions`` leading entries are positions."""

    n_positions: int
    max_position_m: float = MAX_POSITION_M
    max_speed_mps: float = MAX_SPEED_MS
    """Bound on a reported velocity."""
    max_rate_mps: float = PLAUSIBLE_RATE_MPS
    """Bound on how fast a reported position may move between fixes."""
    slack_m: float = JUMP_SLACK_M
    max_gap_s: float = CLOCK_JITTER_S
    last: np.ndarray | None = None
    """The last accepted sample."""
    previous_boot_ms: int | None = None
    previous_time: float | None = None
    """time_boot_ms and receipt time of the previous sample, accepted or not."""

    def check(self, values, boot_ms: int, now: float) -> str | None:
        """None when ``values`` are plausible (and then they become the last accepted
        sample), else the reason they are refused."""
        elapsed = self._elapsed(boot_ms, now)
        self.previous_boot_ms, self.previous_time = int(boot_ms), now
        sample = np.asarray(values, dtype=float)
        if not np.all(np.isfinite(sample)):
            return Reject.NON_FINITE
        positions, velocities = sample[:self.n_positions], sample[self.n_positions:]
        if np.any(np.abs(positions) > self.max_position_m) or \
                np.any(np.abs(velocities) > self.max_speed_mps):
            return Reject.OUT_OF_RANGE
        if self.last is not None:
            step = np.abs(positions - self.last[:self.n_positions])
            if np.any(step > self.max_rate_mps * elapsed + self.slack_m):
                return Reject.JUMP
        self.last = sample
        return None

    def anchor(self, values, boot_ms: int, now: float) -> None:
        """Judge the next sample against ``values`` (another source's estimate of the same
        quantity at ``boot_ms``, received at ``now``), as if it had been accepted."""
        self.last = np.asarray(values, dtype=float)
        self.previous_boot_ms, self.previous_time = int(boot_ms), now

    def _elapsed(self, boot_ms: int, now: float) -> float:
        """Seconds since the previous sample (time_boot_ms wraps; a clock that went back —
        a difference beyond half its range — counts as no time, not as 49 days)."""
        if self.previous_boot_ms is None:
            return 0.0
        ticks = (int(boot_ms) - self.previous_boot_ms) % 2**32
        boot_s = ticks / 1000.0 if ticks < 2**31 else 0.0
        return min(boot_s, now - self.previous_time + self.max_gap_s)


def format_values(values) -> str:
    """A refused message's values, for its first log line."""
    return "[" + ", ".join(f"{v:.6g}" for v in values) + "]"


def plausible_range_m(current_cm: int, min_cm: int, max_cm: int) -> float | None:
    """A DISTANCE_SENSOR reading in metres, or None when the sensor says it is invalid (outside
    its own [min_distance, max_distance], MAVLink's convention for "no reading")."""
    if not (0 <= min_cm <= current_cm <= max_cm) or max_cm == 0:
        return None
    metres = current_cm / 100.0
    return metres if math.isfinite(metres) else None
