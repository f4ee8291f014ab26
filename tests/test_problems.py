"""Each problem's optimum against an independent dense formulation solved by Clarabel."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dmpc_codegen.backends import InterpretedSolver, SolveStatus
from dmpc_codegen.config import SolverParams, config_from_dict
from dmpc_codegen.errors import ProblemError, ThetaError
from dmpc_codegen.problems import PROBLEM_NAMES, build_problem
from dmpc_codegen.safety import landing_allowed

from .reference import solve_reference

N = 12
# eps 1e-6 + polishing: every one of 300 vertical draws solves (1e-9 hit max_iter on ~2 %).
PRECISE = SolverParams(eps_abs=1e-6, eps_rel=1e-6, max_iter=20000, polish=True)
CONFIG = config_from_dict({"usv": {"desired_velocity": [0.5, -0.3]}, "safety": {"backoff_m": 0.05}})


def random_theta(name: str, rng: np.random.Generator) -> dict:
    """θ draws that make input, speed, safety and touchdown constraints active."""
    def planar():
        return np.concatenate([rng.uniform(-8, 8, 2), rng.uniform(-4, 4, 2)])

    def trajectory():
        start, end = rng.uniform(-10, 10, 2), rng.uniform(-10, 10, 2)
        x = np.zeros((N + 1, 4))
        x[:, :2] = np.linspace(start, end, N + 1) + rng.normal(0, 0.3, (N + 1, 2))
        x[:, 2:] = rng.normal(0, 1, (N + 1, 2))
        return x

    if name == "centralized":
        return {"x0_h": planar(), "x0_b": planar(), "v_des": rng.uniform(-1, 1, 2)}
    if name == "distributed_uav":
        return {"x0": planar(), "x_other": trajectory()}
    if name == "distributed_usv":
        return {"x0": planar(), "x_other": trajectory(), "v_des": rng.uniform(-1, 1, 2)}
    if name == "vertical":
        if rng.uniform() < 0.5:  # approach: the safety ramp and speed bounds bind
            d = np.abs(np.linspace(rng.uniform(0, 5), rng.uniform(0, 3), N + 1))
            x0 = [rng.uniform(0.2, 6), rng.uniform(-1.2, 0.5)]
        else:  # final descent over the deck: the touchdown constraint binds
            d = rng.uniform(0, 1, N + 1)
            x0 = [rng.uniform(0.05, 1.5), rng.uniform(-1.0, -0.3)]
        return {"x0": np.array(x0), "d": d, "b": landing_allowed(d, CONFIG.safety)}
    if name == "inner_v":  # a reference through the safety region: its rows bind
        h_ref = np.linspace(rng.uniform(2, 6), rng.uniform(0, 3), N + 1)
        return {"x0": np.array([h_ref[0], rng.uniform(-1, 0)]),
                "x_ref": np.column_stack([h_ref, rng.normal(-0.5, 0.3, N + 1)]),
                "u_ref": rng.normal(-0.5, 0.3, (N, 1)),
                "d": np.abs(np.linspace(rng.uniform(1, 5), rng.uniform(0, 3), N + 1))}
    return {"x0": rng.normal(0, 2, 4), "x_ref": rng.normal(0, 3, (N + 1, 4)),
            "u_ref": rng.normal(0, 2, (N, 2))}


@pytest.fixture(scope="module")
def problems():
    return {name: build_problem(name, CONFIG, N) for name in PROBLEM_NAMES}


@pytest.mark.parametrize("name", PROBLEM_NAMES)
@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**31 - 1))
def test_optimum_matches_independent_formulation(problems, name, seed):
    theta = random_theta(name, np.random.default_rng(seed))
    solver = InterpretedSolver(problems[name], PRECISE)  # cold: no order dependence
    result = solver.solve(solver.qp.pack_theta(**theta))
    assert result.status == SolveStatus.SOLVED
    ours = solver.qp.unpack(result.z)
    reference = solve_reference(name, CONFIG, N, theta)
    for key, value in reference.items():
        np.testing.assert_allclose(ours[key], value, atol=1e-3, rtol=1e-3, err_msg=key)


def test_vertical_gate_changes_cost_values():
    qp = build_problem("vertical", CONFIG, N)
    nominal = qp.evaluate(qp.nominal_theta()).Px.copy()
    gated = qp.evaluate(qp.pack_theta(x0=[1, 0], d=np.full(N + 1, 5.0), b=np.zeros(N + 1))).Px
    assert nominal.size == gated.size == qp.P.nnz
    assert (gated < nominal).sum() == N + 1  # exactly one h² entry per stage is switched off


@pytest.mark.parametrize("name", ["distributed_uav", "vertical", "centralized"])
def test_sizes_grow_linearly(name):
    dims = [build_problem(name, CONFIG, n).dimensions() for n in (50, 100, 200)]
    for key in ("n", "m", "nnz_P", "nnz_A"):
        steps = np.diff([d[key] for d in dims])
        assert steps[1] == 2 * steps[0], key  # affine in N


def test_bad_horizon_and_theta():
    with pytest.raises(ProblemError, match="horizon: must be an integer of at least 2, got 1"):
        build_problem("vertical", CONFIG, 1)
    with pytest.raises(ProblemError, match="unknown name 'lateral'; valid names are: centralized"):
        build_problem("lateral", CONFIG, 10)
    qp = build_problem("distributed_uav", CONFIG, N)
    with pytest.raises(ThetaError, match=r"theta.x_other: expected shape \(13, 4\), got \(12, 4\)"):
        qp.pack_theta(x0=np.zeros(4), x_other=np.zeros((N, 4)))
    with pytest.raises(ThetaError, match="theta: expected 56 entries, got 3"):
        qp.evaluate(np.zeros(3))
    with pytest.raises(ThetaError, match="finite"):
        qp.evaluate(np.full(qp.theta_layout.size, np.nan))


def test_failed_solve_is_not_returned():
    qp = build_problem("distributed_uav", CONFIG, N)
    solver = InterpretedSolver(qp, SolverParams(max_iter=1, check_termination=1))
    result = solver.solve(qp.pack_theta(**random_theta("distributed_uav", np.random.default_rng(1))))
    assert result.status == SolveStatus.MAX_ITER
    assert result.z is None and not result.ok
