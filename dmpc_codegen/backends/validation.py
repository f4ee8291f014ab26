"""The QP data a backend may load: what every backend checks before it solves (issue 9 H1).

OSQP reads a bound at ±INFINITY (1e30) as absent and rejects l > u, but its Python wrapper
only prints that rejection and then solves the data it had before: a θ beyond the range the
QP can represent would pass as a solution of an older θ. So each backend refuses, with
SolveStatus.FAILED, data that are not

- finite, with |q|, |P values| < INFINITY,
- bounds with |l|, |u| ≤ INFINITY (exactly ±INFINITY: deliberately absent) and l ≤ u,
- rows fixed to a value (l = u, e.g. x₀ and the dynamics) at a finite value.

The generated C solver applies the same rules (``solver.c.j2``).
"""

from __future__ import annotations

import numpy as np

from ..qp import INFINITY, QPData


def _first(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])


def _unbounded(name: str, v: np.ndarray) -> str | None:
    bad = ~(np.abs(v) < INFINITY)  # NaN compares false: caught here too
    if bad.any():
        i = _first(bad)
        return f"{name}[{i}] = {float(v[i])!r} is not a finite number below {INFINITY:g}"
    return None


def _bounds(l: np.ndarray, u: np.ndarray) -> str | None:
    for name, v in (("l", l), ("u", u)):
        bad = ~(np.abs(v) <= INFINITY)
        if bad.any():
            i = _first(bad)
            return f"{name}[{i}] = {float(v[i])!r} is beyond OSQP's infinity ±{INFINITY:g}"
    crossed = l > u
    if crossed.any():
        i = _first(crossed)
        return f"l[{i}] = {float(l[i])!r} > u[{i}] = {float(u[i])!r}"
    fixed_at_infinity = (l == u) & (np.abs(l) >= INFINITY)
    if fixed_at_infinity.any():
        i = _first(fixed_at_infinity)
        return f"row {i} is fixed at {float(l[i])!r}: an equality at infinity"
    return None


def invalid_data(data: QPData) -> str | None:
    """Why the QP data at one θ must not be solved, or None when they are valid."""
    return (_unbounded("q", data.q)
            or (None if data.Px is None else _unbounded("P", data.Px))
            or _bounds(data.l, data.u))
