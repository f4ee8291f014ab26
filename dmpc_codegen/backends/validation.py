"""The QP data a backend may load: what every backend checks before it solves.

OSQP reads a bound at ±INFINITY (1e30) as absent and rejects l > u, but its Python wrapper
only prints that rejection and then solves the data it had before: a θ beyond the range the
QP can represent would pass as a solution of an older θ. So each backend refuses, with
SolveStatus.FAILED, data that are not

- finite, with |q|, |P values| < INFINITY,
- bounds with |l|, |u| ≤ INFINITY (exactly ±INFINITY: deliberately absent) and l ≤ u,
- rows fixed to a value (l = u, e.g. x₀ and the dynamics) at a finite value,

and, given the ParametricQP: its declared equality rows have l = u, and P's diagonal is
≥ 0 (necessary for P ⪰ 0; b̄ enters P in problem (2)). The generated C solver applies the
first three rules (``solver.c.j2``); OSQP's own factorization refuses a non-convex P there.
"""

from __future__ import annotations

import numpy as np

from ..qp import INFINITY, ParametricQP, QPData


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


def _declared(data: QPData, qp: ParametricQP) -> str | None:
    eq = qp.equality_rows
    differ = data.l[eq] != data.u[eq]
    if differ.any():
        i = _first(differ)
        return (f"row {i} is an equality (x0 or dynamics) but l = {float(data.l[i])!r} "
                f"!= u = {float(data.u[i])!r}")
    if data.Px is not None:
        diagonal = data.Px[qp.p_diagonal]
        negative = diagonal < 0
        if negative.any():
            i = _first(negative)
            return (f"P's diagonal entry {i} = {float(diagonal[i])!r} < 0: P is not positive "
                    "semidefinite")
    return None


def evaluate_checked(qp: ParametricQP, theta) -> tuple[QPData, str | None]:
    """The QP data at θ, and why they must not be solved (None: valid)."""
    data = qp.evaluate(theta)
    return data, invalid_data(data, qp)


def _plainly_valid(data: QPData, qp: ParametricQP | None) -> bool:
    """The rules above in a few reductions (every solve pays them); False sends the data
    through the checks that say what is wrong. NaN fails every comparison, and with
    −∞ ≤ l ≤ u ≤ ∞ a row fixed at infinity has max l = ∞ or min u = −∞."""
    q, l, u, px = data.q, data.l, data.u, data.Px
    if not (q.min() > -INFINITY and q.max() < INFINITY):
        return False
    if px is not None and px.size and not (px.min() > -INFINITY and px.max() < INFINITY):
        return False
    if not (l.min() >= -INFINITY and l.max() < INFINITY
            and u.min() > -INFINITY and u.max() <= INFINITY and (l <= u).all()):
        return False
    if qp is None:
        return True
    eq = qp.equality_rows
    return bool((data.l[eq] == data.u[eq]).all()
                and (px is None or not qp.p_diagonal.size or px[qp.p_diagonal].min() >= 0))


def invalid_data(data: QPData, qp: ParametricQP | None = None) -> str | None:
    """Why the QP data at one θ must not be solved, or None when they are valid; with
    ``qp``, also checked against what it declares (equality rows, P ⪰ 0's diagonal)."""
    return None if _plainly_valid(data, qp) else first_violation(data, qp)


def first_violation(data: QPData, qp: ParametricQP | None = None) -> str | None:
    """The rules one by one: the first one the data break, or None."""
    return (_unbounded("q", data.q)
            or (None if data.Px is None else _unbounded("P", data.Px))
            or _bounds(data.l, data.u)
            or (None if qp is None else _declared(data, qp)))
