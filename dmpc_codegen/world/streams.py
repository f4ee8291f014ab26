"""Named random streams of the world, derived from the run's seed.

The links keep drawing from ``default_rng(seed).spawn(2)`` (spawn keys (0,) and (1,)). Each
world stream is the SeedSequence of the same seed with its own spawn key, a stable hash of its
name far above any spawned child's index, so the streams are independent of each other and of
the links: changing the wind does not change the waves, and enabling the world leaves the links'
draws as they were.
"""

from __future__ import annotations

import zlib

import numpy as np

STREAMS = ("sea", "wind", "sensors.uav", "sensors.usv", "sensors.deck")
_KEY_OFFSET = 1 << 32


def world_rng(seed: int, name: str) -> np.random.Generator:
    """The generator of stream ``name`` (one of STREAMS) for ``seed``."""
    if name not in STREAMS:
        raise ValueError(f"unknown world stream {name!r}; streams are {', '.join(STREAMS)}")
    key = _KEY_OFFSET + zlib.crc32(name.encode())
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(key,))))
