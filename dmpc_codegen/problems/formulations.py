"""Opt-in reformulations of a problem's QP (``solver.problems.<name>``), each exact for the
plan (x, u) the agents use; the paper's formulation stays the default.

- ``relax_initial_rows``: the stage-0 rows on the state alone (soft speed bounds, the safety
  and touchdown rows of (2), the horizontal speed bounds of (1) and (3)) get bounds
  ±RELAXED_BOUND. x_0 is fixed by the equality rows, and their slacks s_0 appear in no other
  row, so these rows only add a constant (the forced s_0's penalty) to the objective: the
  optimal x, u are unchanged. They matter to ADMM: a measured x_0 just outside a soft bound
  (sensor noise, a heaving deck) forces s_0 > 0, whose multiplier sits at the exact
  penalty's weight (~1000) and takes hundreds of iterations to reach from a warm start.
  The bound is finite and wide (the rows stay OSQP inequalities with the usual ρ: at ±∞ they
  would become "loose" rows whose shifted-in warm-start duals decay at ρ_min). Inputs' rows
  (hard) are kept.
- ``height_gate: bounds`` (problem (2) only): the gated height cost b[k]·Q_v·h² becomes
  Q_v·e_k² with one more variable e_k per stage and the row e_k − h_k ≥ 0 where b[k] = 1,
  ≥ −RELAXED_BOUND where b[k] = 0. P and A no longer depend on θ and every row keeps its
  OSQP type, so a change of b̄ refactors nothing. Minimizing over e gives
  b[k]·Q_v·max(h_k, 0)², which equals the paper's term wherever h_k ≥ 0; the paper's optimum
  (whose h_k ≥ 0 wherever b[k] = 1, the soft safety row h ≥ h_min ≥ 0 being an exact
  penalty) is therefore an optimum here too (same value and gradient at it, convex). b̄ is
  read as binary (b > ½), which is what ``safety.landing_allowed`` gives.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from ..qp import INFINITY, StageSpec

RELAXED_BOUND = 1e6
"""|bound| of a relaxed row: beyond every state the config admits (|p| ≤ 1e4 m, |v| ≤ 100
m/s), so the row is never active, and finite (see the module docstring)."""

VERTICAL_GATE_PARAM = 1
"""Index of b[k] in problem (2)'s stage parameter p_k = [d[k], b[k], ...]."""


def relax_initial_rows(spec: StageSpec) -> StageSpec:
    """``spec`` with its stage-0 state-only rows relaxed (a flag row appended to p_k)."""
    nx, nu = spec.nx, spec.nu
    last = spec.n_stage_param

    def constraints(w, p):
        rows, lower, upper = spec.constraints(w, p[:last])
        rows = ca.vertcat(*rows)
        lower, upper = ca.SX(ca.vertcat(*lower)), ca.SX(ca.vertcat(*upper))
        first = p[last]
        for i in range(rows.numel()):
            if ca.depends_on(rows[i], w[:nx]) and not ca.depends_on(rows[i], w[nx:nx + nu]):
                lower[i] = ca.if_else(first > 0.5, -RELAXED_BOUND, lower[i])
                upper[i] = ca.if_else(first > 0.5, RELAXED_BOUND, upper[i])
        return [rows], [lower], [upper]

    def assemble(fields, N):
        x0, params = spec.assemble(fields, N)
        flag = np.zeros((1, N + 1))
        flag[0, 0] = 1.0
        return x0, ca.vertcat(params, ca.DM(flag))

    return dataclasses.replace(spec, n_stage_param=last + 1, constraints=constraints,
                               assemble=assemble)


def gate_by_bounds(spec: StageSpec, height_weight: float) -> StageSpec:
    """Problem (2) with its b̄-gated height cost moved into bounds (see the module docstring)."""
    nw = spec.nw

    def without_gate(p):
        return ca.vertcat(p[:VERTICAL_GATE_PARAM], 0, p[VERTICAL_GATE_PARAM + 1:])

    def cost(w, p):
        return spec.cost(w[:nw], without_gate(p)) + height_weight * w[nw] ** 2

    def constraints(w, p):
        rows, lower, upper = spec.constraints(w[:nw], p)
        gated = ca.if_else(p[VERTICAL_GATE_PARAM] > 0.5, 0.0, -RELAXED_BOUND)
        return rows + [w[nw] - w[0]], lower + [gated], upper + [INFINITY]

    return dataclasses.replace(spec, n_slack=spec.n_slack + 1, cost=cost,
                               constraints=constraints,
                               blocks={**spec.blocks, "e": (nw, nw + 1)})
