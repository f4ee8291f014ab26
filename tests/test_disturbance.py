"""Offset-free estimation: the observer, the θ field in every problem, and closed-loop tracking."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.stats

from dmpc_codegen.backends import make_solver
from dmpc_codegen.config import config_hash, load_config
from dmpc_codegen.estimation.disturbance import (MEASUREMENT_SIGMA, MODEL_SIGMA_MPS2,
                                                 DisturbanceObserver, observer_model)
from dmpc_codegen.models import disturbance_matrix, uav_horizontal, uav_vertical, usv
from dmpc_codegen.problems import PROBLEM_NAMES, build_problem
from dmpc_codegen.problems.disturbance import DISTURBANCE_MODELS, disturbance_size

PAPER = load_config("configs/paper.yaml")
ON = PAPER.with_overrides({"estimation.disturbance": "on"})


def test_default_problems_have_no_disturbance_field_and_the_option_changes_the_hash():
    assert config_hash(PAPER) != config_hash(ON)
    for name in PROBLEM_NAMES:
        assert "disturbance" not in build_problem(name, PAPER, horizon=5).theta_layout.names


@pytest.mark.parametrize("name", PROBLEM_NAMES)
def test_disturbance_field_enters_every_problems_dynamics_affinely(name):
    qp = build_problem(name, ON, horizon=6)
    off = build_problem(name, PAPER, horizon=6)
    assert qp.theta_layout.names[-1] == "disturbance"
    assert qp.theta_layout["disturbance"].shape == (disturbance_size(name),)
    d = np.linspace(0.3, -0.4, disturbance_size(name))
    nominal = qp.spec.nominal(6)
    with_d = qp.evaluate(qp.pack_theta(**(nominal | {"disturbance": d})))
    nominal.pop("disturbance")
    without = off.evaluate(off.pack_theta(**nominal))
    # Only the dynamics rows' bounds move, by E d each step: the same c_k in l and u.
    rows = qp.equality_rows
    nx = qp.spec.nx
    c = with_d.l[nx:rows.stop].reshape(6, nx)
    models = {"h": uav_horizontal, "b": usv, "v": uav_vertical}
    E = scipy.linalg.block_diag(*[disturbance_matrix(models[s](ON)) for s in DISTURBANCE_MODELS[name]])
    np.testing.assert_allclose(c, np.tile(E @ d, (6, 1)), atol=1e-12)
    np.testing.assert_array_equal(with_d.l[:nx], without.l[:nx])
    np.testing.assert_array_equal(with_d.l[rows.stop:], without.l[rows.stop:])
    np.testing.assert_array_equal(with_d.u[nx:rows.stop], with_d.l[nx:rows.stop])
    # The input cost moves to u − u_s (u_s = −B⁺E d) in (1)–(3): q changes at inputs only.
    stage = qp.spec.nw
    inputs = np.zeros(stage, bool)
    inputs[nx:nx + qp.spec.nu] = True
    changed = (with_d.q != without.q).reshape(-1, stage)
    if name.startswith("inner_"):
        assert not changed.any()
    else:
        assert changed[:, inputs].any() and not changed[:, ~inputs].any()


def test_a_decaying_disturbance_is_predicted_with_its_time_constant():
    config = ON.with_overrides({"estimation.disturbance_time_constant_s": 0.5})
    qp = build_problem("distributed_uav", config, horizon=8)
    theta = qp.nominal_theta()
    theta[qp.theta_layout["disturbance"].offset:] = [1.0, 0.0]
    data = qp.evaluate(theta)
    c = data.l[4:qp.equality_rows.stop].reshape(8, 4)[:, 2]
    decay = np.exp(-config.sample_time / 0.5)
    np.testing.assert_allclose(c / c[0], decay ** np.arange(8), rtol=1e-12)


def test_planned_trajectory_obeys_the_disturbed_model():
    qp = build_problem("distributed_uav", ON, horizon=20)
    solver = make_solver("python", qp, ON.solver)
    other = np.zeros((21, 4))
    other[:, :2] = [-6.0, 6.0]
    d = np.array([0.8, -0.5])
    plan = qp.unpack(solver.solve(qp.pack_theta(x0=np.zeros(4), x_other=other, disturbance=d)).z)
    model = uav_horizontal(ON)
    predicted = plan["x"][:-1] @ model.A.T + plan["u"] @ model.B.T + disturbance_matrix(model) @ d
    np.testing.assert_allclose(plan["x"][1:], predicted, atol=1e-3)


def test_observer_estimates_a_constant_disturbance_without_offset():
    model = usv(PAPER)
    E = disturbance_matrix(model)
    truth = np.array([0.3, -0.2])
    observer = DisturbanceObserver(model, 0.2, np.zeros(4))
    x, rng = np.zeros(4), np.random.default_rng(1)
    for _ in range(1200):
        observer.update(x)
        u = rng.uniform(-0.5, 0.5, 2)
        observer.applied(u)
        x = model.A @ x + model.B @ u + E @ truth
    np.testing.assert_allclose(observer.update(x), truth, atol=1e-6)


def test_observer_nees_lies_in_the_chi_square_band_on_its_own_model():
    """The filter's own model plus a constant disturbance: the averaged NEES of ξ = [x; d]
    over Monte Carlo runs lies within the two-sided 95 % χ² band at (nearly) every step
    (Bar-Shalom's test)."""
    model, sigma = uav_horizontal(PAPER), 0.2
    om = observer_model(model, sigma)
    n = om.phi.shape[0]
    runs, steps = 60, 200
    rng = np.random.default_rng(7)
    E, t = disturbance_matrix(model), model.sample_time
    nees = np.zeros(steps)
    for _ in range(runs):
        xi = np.concatenate([np.zeros(4), rng.normal(0, 0.5, 2)])
        observer = DisturbanceObserver(model, sigma, np.zeros(4))
        observer.xi[:] = xi + rng.multivariate_normal(np.zeros(n), om.covariance)
        for k in range(steps):
            y = xi[:4] + rng.normal(0, MEASUREMENT_SIGMA, 4)
            observer.update(y)
            error = observer.xi - xi
            nees[k] += error @ np.linalg.solve(om.covariance, error)
            u = rng.uniform(-1, 1, 2)
            observer.applied(u)
            w = np.concatenate([E @ rng.normal(0, MODEL_SIGMA_MPS2 / np.sqrt(t), 2),
                                rng.normal(0, sigma * np.sqrt(t), 2)])
            xi = om.phi @ xi + om.gamma @ u + w
    per_step = nees[20:] / runs  # each ~ χ²(n·runs)/runs when the filter is consistent
    low, high = scipy.stats.chi2.ppf([0.025, 0.975], n * runs) / runs
    inside = np.mean((per_step >= low) & (per_step <= high))
    assert inside >= 0.9, (inside, per_step.min(), per_step.max(), low, high)
    assert low <= per_step.mean() <= high


def _hover_offset(config, steps=300) -> float:
    """Closed loop of problem (3) on its own model pushed by a constant 0.6 m/s² (a 6 m/s wind
    on k_d = 0.1): the steady-state distance to a fixed target."""
    from dmpc_codegen.agents.disturbance import OwnDisturbance

    qp = build_problem("distributed_uav", config, horizon=30)
    solver = make_solver("python", qp, config.solver)
    model = uav_horizontal(config)
    push = disturbance_matrix(model) @ np.array([0.6, -0.4])
    target = np.zeros((31, 4))
    target[:, :2] = [3.0, -2.0]
    estimate = OwnDisturbance(config, ("h",))
    x = np.zeros(4)
    for _ in range(steps):
        estimate.update({"h": x})
        result = solver.solve(qp.pack_theta(x0=x, x_other=target, **estimate.theta("h")))
        u = qp.unpack(result.z)["u"][0]
        estimate.applied(u)
        x = model.A @ x + model.B @ u + push
    return float(np.hypot(*(x[:2] - target[0, :2])))


def test_offset_free_control_tracks_under_a_constant_disturbance_without_offset():
    assert _hover_offset(PAPER) > 0.2  # the paper's model settles off target
    assert _hover_offset(ON) < 5e-3


def test_wind_limit_needs_the_disturbance_estimate():
    from dmpc_codegen.errors import ConfigError

    with pytest.raises(ConfigError, match=r"^safety\.max_wind_mps: needs estimation\.disturbance: on"):
        PAPER.with_overrides({"safety.max_wind_mps": 8.0})


@pytest.mark.parametrize("wind,lands", [(3.0, True), (10.0, False)])
def test_uav_holds_at_h_s_while_the_estimated_wind_exceeds_the_limit(wind, lands):
    from dmpc_codegen.sim.simulator import simulate

    config = load_config("configs/scenarios/nominal.yaml").with_overrides({
        "horizon": 40, "duration_s": 15.0, "world.wind.mean_mps": [wind * 0.6, wind * 0.8],
        "estimation.disturbance": "on", "safety.max_wind_mps": 6.0})
    result = simulate(config, "distributed")
    assert result.summary["landed"] is lands
    assert result.summary["safety_violation_steps"] == 0
    if not lands:  # it held up high once the estimate had converged (well within 3 s)
        late = [r["uav_h"] for r in result.rows if r["t"] > 3.0]
        assert min(late) >= config.safety.h_s - 0.3


def test_the_estimated_disturbance_is_in_the_rows_and_the_summary_only_when_on():
    from dmpc_codegen.sim.simulator import simulate

    config = load_config("configs/scenarios/nominal.yaml").with_overrides({
        "horizon": 40, "duration_s": 15.0, "world.wind.mean_mps": [4.0, -3.0],
        "usv.desired_velocity": None})
    off = simulate(config, "distributed")
    assert "uav_dist_x" not in off.rows[0] and "disturbance_estimate" not in off.summary.to_dict()
    on = simulate(config.with_overrides({"estimation.disturbance": "on"}), "distributed")
    # The linear world's wind acts through the model's own drag: d = k_d·w exactly.
    expected = np.asarray(config.uav.drag) * [4.0, -3.0]
    last = on.rows[-2]
    np.testing.assert_allclose([last["uav_dist_x"], last["uav_dist_y"]], expected, atol=0.02)
    estimate = on.summary.to_dict()["disturbance_estimate"]
    np.testing.assert_allclose(estimate["uav"]["final"][:2], expected, atol=0.02)
    np.testing.assert_allclose(estimate["usv"]["final"], [0.0, 0.0], atol=1e-6)


def test_centralized_uav_estimates_the_usvs_current_from_the_states_it_receives():
    """Centralized: the UAV plans the USV's inputs, so it estimates the USV's disturbance from
    the USV's states and the inputs it sent. In a current c the boat's drag pushes it with
    k_d,b·c, which the estimate converges to as the USV agent's own one does (distributed)."""
    from dmpc_codegen.sim.simulator import simulate

    config = load_config("configs/scenarios/nominal.yaml").with_overrides({
        "horizon": 40, "duration_s": 15.0, "world.sea.current_mps": [0.4, -0.3],
        "estimation.disturbance": "on"})
    expected = np.asarray(config.usv.drag) * [0.4, -0.3]
    finals = {}
    for algorithm in ("centralized", "distributed"):
        result = simulate(config, algorithm)
        finals[algorithm] = result.summary.to_dict()["disturbance_estimate"]["usv"]["final"]
        assert result.summary["safety_violation_steps"] == 0
    np.testing.assert_allclose(finals["centralized"], expected, atol=0.01)
    np.testing.assert_allclose(finals["centralized"], finals["distributed"], atol=1e-3)


class _Estimate:
    """Stands in for the UAV's horizontal observer: returns the d̂ it is given."""

    def __init__(self):
        self.d = np.zeros(2)

    def update(self, measured):
        return self.d.copy()


@pytest.mark.parametrize("hold_s", [0.0, 1.0])
def test_wind_limit_holds_until_the_estimate_stayed_within_it_for_the_hold_time(hold_s):
    from dmpc_codegen.agents.disturbance import OwnDisturbance, may_descend

    config = ON.with_overrides({"safety.max_wind_mps": 6.0, "safety.max_wind_hold_s": hold_s})
    own = OwnDisturbance(config, ("h",))
    estimate = own.observers["h"] = _Estimate()
    k_d = np.asarray(config.uav.drag)
    allowed = []
    for step in range(60):
        estimate.d = k_d * ([8.0, 0.0] if step == 30 else [3.0, 4.5])  # |ŵ| 8, else 5.4
        own.update({"h": np.zeros(4)})
        allowed.append(may_descend(config, True, own))
    held = [step for step, ok in enumerate(allowed) if not ok]
    hold_steps = round(hold_s / config.sample_time)
    # From the start too: the first hold_steps steps have not seen the wind that long.
    assert held == list(range(hold_steps)) + list(range(30, 31 + hold_steps))
