"""The safety and trust rules exactly at their limits: where `>` and `>=`, or d_l and d_s, differ.

Each case sits on (or one unit beside) a boundary that a plausible slip in the code would move;
the expected side follows from the rule's documented statement, not from the code.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from dmpc_codegen.agents import StepOutput, UAVMeasurement
from dmpc_codegen.agents.guard import StaleGuard
from dmpc_codegen.backends import solver_factory
from dmpc_codegen.backends.warm_start import shift_iterate, shifting
from dmpc_codegen.config import SafetyParams, config_from_dict
from dmpc_codegen.config.world import TouchdownParams
from dmpc_codegen.problems import build_problem
from dmpc_codegen.record.summary import summarize
from dmpc_codegen.safety import landing_allowed, min_height, planned_min_height
from dmpc_codegen.world.touchdown import Touchdown, classify

CONFIG = config_from_dict({"horizon": 20, "outer_horizon": 20, "inner_horizon": 10})
LIMITS = TouchdownParams(max_relative_speed_mps=0.5, max_pad_tilt_deg=10.0)


def rows_ending(final: dict, margins=(0.5, 0.3)) -> list[dict]:
    """A short run's rows: the given margins, then ``final`` (the touchdown row)."""
    rows = [{"t": 0.05 * k, "step": k, "uav_h": 2.0, "d": 3.0, "uav_w": -0.2, "margin": m}
            for k, m in enumerate(margins)]
    k = len(rows)
    return rows + [{"t": 0.05 * k, "step": k, "uav_h": 0.0, "uav_w": -0.2, "margin": 0.0, **final}]


def summary_of(rows: list[dict]):
    return summarize(CONFIG, "distributed", "python", rows, {}, None)


# ── touchdown: where on the pad, how fast, how tilted ──────────────────────────────────────

@pytest.mark.parametrize("d, outcome", [
    (0.5 * (CONFIG.safety.d_l + CONFIG.safety.d_s), "off_pad"),  # beyond the landing disc
    (CONFIG.safety.d_l, "off_pad"),  # the disc is d < d_l
    (0.99 * CONFIG.safety.d_l, "landed"),
])
def test_a_summary_touchdown_outside_the_landing_disc_is_off_pad(d, outcome):
    assert CONFIG.safety.d_l < 0.5 * (CONFIG.safety.d_l + CONFIG.safety.d_s) < CONFIG.safety.d_s
    summary = summary_of(rows_ending({"d": d}))
    assert summary.touched_down and summary.touchdown_outcome == outcome
    assert summary.landed == (outcome == "landed")
    assert summary.landing_time_s == (summary.simulated_s if outcome == "landed" else None)


@pytest.mark.parametrize("speed, tilt, outcome", [
    (0.5, 3.0, "landed"),  # exactly at the closing-speed limit: within it
    (np.nextafter(0.5, 1.0), 3.0, "hard_landing"),
    (0.2, 10.0, "landed"),  # exactly at the tilt limit: within it
    (0.2, np.nextafter(10.0, 11.0), "tilted_deck"),
])
def test_touchdown_exactly_at_a_limit_is_within_it(speed, tilt, outcome):
    assert classify(Touchdown(0.3, speed, tilt, 0.0), 1.0, LIMITS) == outcome


def test_the_summary_takes_the_touchdown_from_the_final_row_and_the_view_error_from_the_steps():
    rows = rows_ending({"d": 0.3, "uav_w": -0.6, "pad_tilt": 4.0, "pad_z": 0.25,
                        "uav_est_err": 9.0, "usv_est_err": 9.0})  # no agent measured the final row
    for row, uav, usv in zip(rows, (0.1, 0.3), (0.2, 0.6)):
        row.update(uav_est_err=uav, usv_est_err=usv)
    summary = summary_of(rows)
    assert summary.touchdown_outcome == "hard_landing"  # descending at 0.6 m/s onto a still pad
    assert (summary.touchdown_relative_speed_mps, summary.touchdown_pad_tilt_deg,
            summary.touchdown_heave_m) == (0.6, 4.0, 0.25)
    assert summary.estimation_error_m == {
        role: {"mean": pytest.approx(np.mean(v)), "p95": pytest.approx(np.percentile(v, 95)),
               "max": max(v)} for role, v in (("uav", [0.1, 0.3]), ("usv", [0.2, 0.6]))}
    assert summary.world == CONFIG.world.model_dump(mode="json")
    bare = summary_of(rows_ending({"d": 0.3}))  # rows without the deck's columns: a still pad
    assert (bare.touchdown_pad_tilt_deg, bare.touchdown_heave_m) == (0.0, 0.0)
    tilted = summary_of(rows_ending({"d": 0.3, "pad_tilt": 12.0}))
    assert tilted.touchdown_outcome == "tilted_deck" and tilted.touchdown_pad_tilt_deg == 12.0


# ── the safety region's tolerance ─────────────────────────────────────────────────────────

def test_a_one_millimetre_violation_is_counted_and_solver_noise_is_not():
    summary = summary_of(rows_ending({"d": 0.3}, margins=(0.4, -1e-3, -5e-7, 0.0)))
    assert summary.safety_violation_steps == 1
    assert summary.min_safety_margin_m == -1e-3
    assert summary_of(rows_ending({"d": 0.3}, margins=(0.4, -5e-7))).safety_violation_steps == 0


# ── the stale-plan guard ──────────────────────────────────────────────────────────────────

def test_the_guard_holds_off_until_the_usv_is_more_than_after_steps_silent():
    guard = StaleGuard(CONFIG, solver_factory("python", CONFIG), "distributed", after_steps=20)
    low = UAVMeasurement(np.zeros(4), np.array([2.0, -0.5]))
    descend = StepOutput(np.array([0.1, 0.2, -1.0]), [], (0.0, 0.0), {})
    out, active = guard(30, low, descend, last_contact_step=10)  # exactly after_steps old
    assert not active and out is descend and guard.active_steps == 0
    out, active = guard(31, low, descend, last_contact_step=10)
    assert active and out.command[2] > 0 and guard.active_steps == 1


# ── the shifted warm start ────────────────────────────────────────────────────────────────

@pytest.mark.parametrize("warm, shift", [(True, True), (True, False), (False, True), (False, False)])
def test_the_warm_start_shifts_only_when_both_settings_are_on(warm, shift):
    from dmpc_codegen.config import SolverParams

    assert shifting(SolverParams(warm_start=warm, shift_warm_start=shift)) is (warm and shift)


@pytest.mark.parametrize("n", [1, 2, 7])
def test_the_shifted_dual_moves_each_constraint_rows_multiplier_n_stages_ahead(n):
    """Against the QP's row layout (qp.py): [x_0 = x0 | x_{k+1} = A x_k + B u_k | stage rows of
    w_k], each multiplier taken from the row that constrains the same quantity n stages later."""
    N = 10
    qp = build_problem("vertical", CONFIG, N)
    nx, nw = qp.spec.nx, qp.spec.nw
    stage_rows = (qp.m - (N + 1) * nx) // (N + 1)
    z, y = np.arange(qp.n, dtype=float), 1000.0 + np.arange(qp.m, dtype=float)
    z1, y1 = shift_iterate(qp, z, y, n)

    def dynamics(k):  # rows of x_{k+1} = A x_k + B u_k
        return y[nx + k * nx: nx + (k + 1) * nx]

    def stage(k):
        start = (N + 1) * nx + k * stage_rows
        return y[start:start + stage_rows]

    expected = [dynamics(n - 1)]  # the row that fixed x_n now fixes x_0
    expected += [dynamics(min(k + n, N - 1)) for k in range(N)]
    expected += [stage(min(k + n, N)) for k in range(N + 1)]
    np.testing.assert_array_equal(y1, np.concatenate(expected))
    np.testing.assert_array_equal(
        z1, np.concatenate([z[min(k + n, N) * nw:(min(k + n, N) + 1) * nw] for k in range(N + 1)]))


@pytest.mark.parametrize("problem", ["distributed_uav", "centralized"])
@pytest.mark.parametrize("n", [1, 3, 10, 13])
def test_the_shift_is_the_row_layouts_gather_on_every_problem_and_beyond_the_horizon(problem, n):
    """The shift is a cached gather (``shift_gather``): on random iterates of problems with
    other state and stage-row counts than (2), and shifts up to past the horizon, it equals
    the row layout entry by entry, and the cached indices cannot be written through."""
    from dmpc_codegen.backends.warm_start import shift_gather

    N = 10
    qp = build_problem(problem, CONFIG, N)
    nx, nw = qp.spec.nx, qp.spec.nw
    rows = (qp.m - (N + 1) * nx) // (N + 1)
    rng = np.random.default_rng(n)
    z, y = rng.normal(size=qp.n), rng.normal(size=qp.m)
    z1, y1 = shift_iterate(qp, z, y, n)
    dynamics = y[nx:(N + 1) * nx].reshape(N, nx)
    stage = y[(N + 1) * nx:].reshape(N + 1, rows)
    expected = [dynamics[min(n, N) - 1]] + [dynamics[min(k + n, N - 1)] for k in range(N)]
    expected += [stage[min(k + n, N)] for k in range(N + 1)]
    np.testing.assert_array_equal(y1, np.concatenate(expected))
    np.testing.assert_array_equal(z1, z.reshape(N + 1, nw)[np.minimum(np.arange(N + 1) + n, N)].ravel())
    for index in shift_gather(N, nx, qp.n, qp.m, n):
        with pytest.raises(ValueError):
            index[0] = 0


# ── the planned floor of problems (2) and (4) ─────────────────────────────────────────────

@pytest.mark.parametrize("d", [0.0, 0.5, np.nextafter(1.0, 0.0), 1.0, 1.25, 1.5, 2.0, 3.0])
def test_planned_floor_adds_the_backoff_from_the_landing_disc_edge_on(d):
    """h_min(d) + backoff where d ≥ d_l, h_min(d) = 0 inside the disc; numeric and CasADi alike."""
    safety = SafetyParams(h_s=4.0, d_s=2.0, d_l=1.0, backoff_m=0.1)
    ramp = min(max((d - 1.0) / (2.0 - 1.0), 0.0), 1.0)
    expected = 4.0 * ramp + (0.1 if d >= 1.0 else 0.0)
    assert float(planned_min_height(d, safety)) == pytest.approx(expected, abs=1e-12)
    symbol = ca.SX.sym("d")
    f = ca.Function("floor", [symbol], [planned_min_height(symbol, safety)])
    assert float(f(d)) == pytest.approx(expected, abs=1e-12)
    np.testing.assert_allclose(planned_min_height(np.array([d, d]), safety), [expected] * 2)


def test_the_safety_ramp_is_scaled_by_the_ramp_width():
    """d_s − d_l = 2 m (the other tests' 1 m cannot tell dividing by it from multiplying)."""
    safety = SafetyParams(h_s=4.0, d_s=3.0, d_l=1.0)
    assert float(min_height(2.0, safety)) == pytest.approx(2.0)
    symbol = ca.SX.sym("d")
    f = ca.Function("h_min", [symbol], [min_height(symbol, safety)])
    assert float(f(2.5)) == pytest.approx(3.0)


@pytest.mark.parametrize("d", [0.0, np.nextafter(2.0, 0.0), 2.0, 3.0])
def test_landing_is_allowed_strictly_inside_d_s_numeric_and_casadi_alike(d):
    safety = SafetyParams(h_s=4.0, d_s=2.0, d_l=1.0)
    expected = 1.0 if d < 2.0 else 0.0
    np.testing.assert_array_equal(landing_allowed(np.array([d]), safety), [expected])
    symbol = ca.SX.sym("d")
    f = ca.Function("b", [symbol], [landing_allowed(symbol, safety)])
    assert float(f(d)) == expected
