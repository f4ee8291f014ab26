"""Dropout windows: the one test of whether a step falls inside a communication break."""

from __future__ import annotations

from collections.abc import Iterable

WINDOW_EPS_S = 1e-9
"""Slack on the window start, so that k·T_s computed in floating point lands inside."""


def in_window(step: int, sample_time: float, windows: Iterable[tuple[float, float]]) -> bool:
    """True when t = step·T_s lies in some [start, start + duration) of ``windows`` (seconds)."""
    t = step * sample_time
    return any(start <= t + WINDOW_EPS_S < start + duration for start, duration in windows)


def config_windows(dropouts) -> list[tuple[float, float]]:
    """(start_s, duration_s) pairs of a config's ``comms.dropouts``."""
    return [(d.start_s, d.duration_s) for d in dropouts]
