"""Stage-row builders shared by the problems: hard input boxes and slack-softened bounds."""

from __future__ import annotations

import casadi as ca

from ..qp import INFINITY


def box(values, bound: float):
    """Hard |v_i| ≤ bound for each entry of ``values``: returns (rows, lower, upper)."""
    n = values.numel()
    return [values], [-bound * ca.DM.ones(n)], [bound * ca.DM.ones(n)]


def soft_box(values, slacks, lower: float, upper: float):
    """lower − s_i ≤ v_i ≤ upper + s_i, one slack s_i per entry."""
    n = values.numel()
    return ([values + slacks, values - slacks],
            [lower * ca.DM.ones(n), -INFINITY * ca.DM.ones(n)],
            [INFINITY * ca.DM.ones(n), upper * ca.DM.ones(n)])


def soft_lower(values, slacks, lower):
    """v_i + s_i ≥ lower_i."""
    return [values + slacks], [lower], [INFINITY * ca.DM.ones(values.numel())]


def nonnegative(slacks):
    """s ≥ 0."""
    n = slacks.numel()
    return [slacks], [ca.DM.zeros(n)], [INFINITY * ca.DM.ones(n)]


def combine(*parts):
    """Concatenate several (rows, lower, upper) triples."""
    rows, lower, upper = [], [], []
    for r, lo, up in parts:
        rows += r
        lower += lo
        upper += up
    return rows, lower, upper


def slack_cost(slacks, linear: float, quadratic: float):
    """Exact-penalty cost of slacks: linear·Σs + quadratic·Σs²."""
    return linear * ca.sum1(slacks) + quadratic * ca.sumsqr(slacks)
