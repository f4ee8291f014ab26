"""Each problem's optimum against an independent dense formulation solved by Clarabel."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dmpc_codegen.backends import InterpretedSolver, SolveStatus
from dmpc_codegen.config import SolverParams
from dmpc_codegen.errors import ProblemError, ThetaError
from dmpc_codegen.problems import PROBLEM_NAMES, build_problem

from .helpers.problems import CONFIG, N, PRECISE, random_theta
from .helpers.reference import solve_reference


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
