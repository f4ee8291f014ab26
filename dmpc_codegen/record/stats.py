"""The one percentile helper: summary statistics of a sample, by name."""

from __future__ import annotations

import numpy as np

TIMING_STATS = ("mean", "median", "p95", "max")
"""The statistics of an iteration-time sample in summary.json."""


def sample_stats(values, names=TIMING_STATS) -> dict:
    """{name: value} over the finite values; every value None for an empty sample.

    Names: ``count``, ``mean``, ``median``, ``max``, ``min`` or ``pNN`` (the NN-th percentile,
    numpy's linear interpolation). NaNs (steps without a measurement) are left out.
    """
    v = np.asarray([x for x in values if x is not None], dtype=float)
    v = v[np.isfinite(v)]
    out = {}
    for name in names:
        if name == "count":
            out[name] = int(v.size)
        elif v.size == 0:
            out[name] = None
        elif name in ("mean", "median", "max", "min"):
            out[name] = float(getattr(np, name)(v))
        elif name.startswith("p") and name[1:].isdigit():
            out[name] = float(np.percentile(v, int(name[1:])))
        else:
            raise ValueError(f"unknown statistic {name!r}")
    return out


def timing_stats(ms) -> dict:
    """mean, median, p95 and max of iteration times (ms)."""
    return sample_stats(ms, TIMING_STATS)
