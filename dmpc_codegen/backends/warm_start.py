"""Shifted warm starts: start each solve from the previous iterate moved along the horizon.

A receding-horizon QP solved n steps after the previous one asks for (nearly) the previous
trajectory from stage n on. Starting OSQP there, rather than from the previous iterate as it
is, cuts the ADMM iterations (the vertical QP's ~50–70 to ~10 in a nominal landing). The
optimum and its tolerance are unchanged (the iterate it ends on differs within tolerance).
Every Solver has ``shift_warm_start(n)`` (a no-op unless ``solver.warm_start`` and
``solver.shift_warm_start`` are on, and where the library has no warm start); the Planner
calls it before each solve with the steps elapsed since the previous one.
"""

from __future__ import annotations

import functools

import numpy as np

from ..qp import ParametricQP


def shifting(settings) -> bool:
    """Whether solvers with these settings shift their warm start along the horizon."""
    return bool(settings.warm_start and settings.shift_warm_start)


@functools.lru_cache(maxsize=256)
def _shifted_index(count: int, n: int) -> np.ndarray:
    """Block k ← block k+n (the last one repeated): built once per (count, n), read-only."""
    index = np.minimum(np.arange(count) + n, count - 1)
    index.flags.writeable = False
    return index


def _shift_blocks(v: np.ndarray, count: int, n: int) -> np.ndarray:
    """``count`` equal blocks of v, block k ← block k+n (the last one repeated)."""
    return v.reshape(count, -1)[_shifted_index(count, n)].ravel()


def _shifted(N: int, nx: int, z: np.ndarray, y: np.ndarray, n: int):
    """(z, y) of the stage-major sparse QP moved n stages ahead (see qp.py's row layout)."""
    z = _shift_blocks(z, N + 1, n)
    dynamics = y[nx:(N + 1) * nx].reshape(N, nx)
    initial = dynamics[min(n, N) - 1]  # the row that fixed x_n now fixes x_0
    stage = _shift_blocks(y[(N + 1) * nx:], N + 1, n)
    return z, np.concatenate([initial, _shift_blocks(dynamics.ravel(), N, n), stage])


@functools.lru_cache(maxsize=256)
def shift_gather(N: int, nx: int, n_z: int, m: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(iz, iy) with the n-stage shift of (z, y) = (z[iz], y[iy]): the shift only moves
    entries, so it is one gather per vector (a shift costs about half the block formula's
    dozen numpy calls: 18 against 35 µs for (2) at N = 100). Built once per layout and n,
    read-only."""
    iz, iy = _shifted(N, nx, np.arange(n_z), np.arange(m), n)
    iz.flags.writeable = iy.flags.writeable = False
    return iz, iy


def shift_iterate(qp: ParametricQP, z: np.ndarray, y: np.ndarray, n: int):
    """(z, y) of the stage-major sparse QP moved n stages ahead (see qp.py's row layout)."""
    iz, iy = shift_gather(qp.horizon, qp.spec.nx, qp.n, qp.m, n)
    return np.asarray(z, dtype=float)[iz], np.asarray(y, dtype=float)[iy]
