"""``solver.problems.<name>.fallback: piqp``: where OSQP stops at its iteration budget, PIQP
answers the same θ at the optimum (an independent dense solve), OSQP restarts from that
answer, and solves OSQP completes are OSQP's own; PIQP's duality-gap tolerance key."""

import numpy as np
import pytest

from dmpc_codegen.backends import SolveStatus, make_solver, solver_factory
from dmpc_codegen.backends.fallback import FallbackSolver
from dmpc_codegen.problems import build_problem

from .helpers.problems import CONFIG, N, PRECISE, random_theta
from .helpers.reference import solve_reference

BUDGET = 5
"""OSQP's first termination check: the draws below need more, so every one falls back."""


def _config(entry: dict, solver: dict | None = None):
    return CONFIG.with_overrides({"solver": {**(solver or {}),
                                             "problems": {"vertical": entry}}})


def _draws(count: int, seed: int = 11):
    rng = np.random.default_rng(seed)
    qp = build_problem("vertical", CONFIG, N)
    return [(values, qp.pack_theta(**values))
            for values in (random_theta("vertical", rng) for _ in range(count))]


def test_a_solve_osqp_does_not_finish_is_answered_at_the_optimum():
    precise = {"eps_abs": 1e-7, "eps_rel": 1e-7}
    config = _config({"max_iter": BUDGET, "fallback": "piqp", "duality_gap_eps": 1e-7}, precise)
    solver = solver_factory("python", config)("vertical", N)
    plain = make_solver("python", solver.qp, config.solver.for_problem("vertical"))
    for values, theta in _draws(8):
        assert plain.solve(theta).status is SolveStatus.MAX_ITER
        result = solver.solve(theta)
        assert result.ok and result.iterations > BUDGET
        plan, reference = solver.qp.unpack(result.z), solve_reference("vertical", CONFIG, N, values)
        for block in ("x", "u"):
            np.testing.assert_allclose(plan[block], reference[block], atol=1e-3, rtol=1e-3)
    assert solver.fallbacks == 8


@pytest.mark.parametrize("backend", ["python", pytest.param("compiled", marks=pytest.mark.slow)])
def test_after_a_fallback_osqp_starts_at_its_answer(backend, tmp_path):
    """Solving the same θ again needs no fallback: OSQP was warm-started at PIQP's primal and
    dual solution (from its last iterate it would stop at the budget again)."""
    config = _config({"max_iter": BUDGET, "fallback": "piqp", "duality_gap_eps": 1e-6},
                     {"eps_abs": 1e-4, "eps_rel": 1e-4})
    if backend == "compiled":
        from dmpc_codegen.codegen import generate_solvers
        generate_solvers(config, [("vertical", N)], tmp_path, c_test=False, jobs=1)
    solver = solver_factory(backend, config, tmp_path)("vertical", N)
    assert isinstance(solver, FallbackSolver)
    for count, (_, theta) in enumerate(_draws(4, seed=3), start=1):
        first = solver.solve(theta)
        assert solver.fallbacks == count  # the first solve did fall back: else nothing to test
        again = solver.solve(theta)
        assert first.ok and again.ok and again.iterations <= BUDGET
        assert solver.fallbacks == count


def test_solves_osqp_finishes_are_osqps_own():
    config = _config({"fallback": "piqp"})
    wrapped = solver_factory("python", config)("vertical", N)
    plain = solver_factory("python", CONFIG)("vertical", N)
    assert isinstance(wrapped, FallbackSolver) and not isinstance(plain, FallbackSolver)
    for _, theta in _draws(6):
        a, b = wrapped.solve(theta), plain.solve(theta)
        assert a.status is b.status is SolveStatus.SOLVED and a.iterations == b.iterations
        assert np.array_equal(a.z, b.z)
    assert wrapped.fallbacks == 0


def test_piqp_stops_on_the_duality_gap_tolerance_it_is_given():
    qp = build_problem("vertical", CONFIG, N)
    strict = make_solver("piqp", qp, CONFIG.solver)
    loose = make_solver("piqp", qp, CONFIG.solver.model_copy(update={"duality_gap_eps": 1e-3}))
    exact = make_solver("python", qp, PRECISE)
    fewer = 0
    for _, theta in _draws(10):
        a, b, reference = strict.solve(theta), loose.solve(theta), exact.solve(theta)
        assert a.ok and b.ok and reference.ok and b.iterations <= a.iterations
        fewer += b.iterations < a.iterations
        u0, u0_ref = qp.unpack(b.z)["u"][0, 0], qp.unpack(reference.z)["u"][0, 0]
        assert abs(u0 - u0_ref) <= 2e-2  # the applied input: 1 % of its range [-1, 1]
    assert fewer >= 5


def test_the_piqp_key_is_no_osqp_setting():
    settings = _config({"duality_gap_eps": 1e-3}).solver.for_problem("vertical")
    assert settings.duality_gap_eps == 1e-3
    assert "duality_gap_eps" not in settings.osqp_settings()
    assert settings.osqp_settings() == CONFIG.solver.osqp_settings()


def test_piqp_factors_the_kkt_system_it_is_given():
    import piqp

    qp = build_problem("vertical", CONFIG, N)
    chosen = CONFIG.solver.model_copy(update={"piqp_kkt_solver": "sparse_ldlt"})
    ldlt, multistage = make_solver("piqp", qp, chosen), make_solver("piqp", qp, CONFIG.solver)
    assert ldlt._solver.settings.kkt_solver == piqp.KKTSolver.sparse_ldlt
    assert multistage._solver.settings.kkt_solver == piqp.KKTSolver.sparse_multistage
    for _, theta in _draws(4):
        a, b = ldlt.solve(theta), multistage.solve(theta)
        assert a.ok and b.ok
        np.testing.assert_allclose(a.z, b.z, atol=1e-5)


def test_a_solve_both_solvers_fail_is_a_failure_the_planner_does_not_apply():
    """PIQP stopped at one interior point iteration: the step is failed as without the
    fallback (no z, PIQP's status), no fallback is counted, OSQP's warm start stays the last
    good answer, and the Planner falls back on its previous plan, shifted."""
    from dmpc_codegen.agents.planner import Planner

    config = _config({"max_iter": BUDGET, "fallback": "piqp"})
    solver = solver_factory("python", config)("vertical", N)
    planner = Planner(solver)
    (first, _), (second, _) = _draws(2)
    good = planner.solve(0, **first)
    assert planner.last_result.ok and solver.fallbacks == 1
    kept = [np.copy(part) for part in solver.primary._iterate]
    solver.fallback._solver.settings.max_iter = 1
    plan = planner.solve(1, **second)
    assert planner.last_result.z is None and planner.last_result.status is SolveStatus.MAX_ITER
    assert planner.failures == 1 and solver.fallbacks == 1
    for part, before in zip(solver.primary._iterate, kept):
        assert np.array_equal(part, before)
    np.testing.assert_array_equal(plan.u, good.shifted_to(1).u)


def test_bench_qp_solves_with_the_problems_fallback_as_the_agents_do():
    """`bench qp` built its solvers without solver.problems.<name>.fallback: with an iteration
    budget every draw failed there, while an agent's solves fell back to PIQP."""
    from dmpc_codegen.bench.qp_scaling import run_backend
    qp = build_problem("vertical", CONFIG, N)
    thetas = [theta for _, theta in _draws(4)]
    budget_only = run_backend("python", qp, _config({"max_iter": BUDGET}), thetas)
    with_piqp = run_backend("python", qp, _config({"max_iter": BUDGET, "fallback": "piqp"}),
                            thetas)
    assert budget_only.failures == 4
    assert with_piqp.failures == 0 and min(with_piqp.iterations) > BUDGET


PROBLEMS = ("centralized", "vertical", "distributed_uav", "distributed_usv", "inner_h",
            "inner_b", "inner_v")
SMALL = {"horizon": 20, "outer_horizon": 20, "inner_horizon": 10}


def _everywhere(entry: dict):
    """Small horizons, and ``entry`` for every problem (an iteration budget of one ADMM
    iteration: no solve finishes, below OSQP's first termination check)."""
    return CONFIG.with_overrides({**SMALL, "solver.problems": {p: entry for p in PROBLEMS}})


@pytest.mark.parametrize("algorithm", ["centralized", "distributed", "cascade"])
def test_every_solver_an_agent_builds_answers_with_its_configured_fallback(algorithm):
    from dmpc_codegen.agents import make_agents
    from dmpc_codegen.bench.qp_scaling import perturbed_thetas

    config = _everywhere({"max_iter": 1, "fallback": "piqp"})
    made = []

    def recording(problem, horizon):
        made.append(solver_factory("python", config)(problem, horizon))
        return made[-1]

    make_agents(config, recording, algorithm)
    assert made
    for solver in made:
        theta, = perturbed_thetas(solver.qp, 1)
        plain = make_solver("python", solver.qp, config.solver.for_problem(solver.qp.name))
        assert plain.solve(theta).status is SolveStatus.MAX_ITER, solver.qp.name
        assert isinstance(solver, FallbackSolver) and solver.solve(theta).ok, solver.qp.name


def test_a_problem_solved_by_piqp_gets_no_fallback_and_one_without_the_key_none():
    config = _everywhere({"backend": "piqp", "fallback": "piqp"})
    assert solver_factory("python", config)("vertical", 10).backend == "piqp"
    assert not isinstance(solver_factory("python", config)("vertical", 10), FallbackSolver)
    plain = _everywhere({"max_iter": 1})
    assert not isinstance(solver_factory("python", plain)("vertical", 10), FallbackSolver)


def test_bench_replay_variants_solve_with_the_problems_fallback():
    from dmpc_codegen.bench.problem_replay import Sequence, _variant_solver

    config = _everywhere({"max_iter": 1, "fallback": "piqp"})
    sequence = Sequence(label="budget", config=config, horizon=10)
    _, solver = _variant_solver(sequence, "inner_v", "budget", {}, "unused")
    assert isinstance(solver, FallbackSolver)


@pytest.mark.slow
def test_the_horizon_sweeps_generated_solvers_solve_with_the_problems_fallback(tmp_path):
    from dmpc_codegen.bench.compiled_factory import generating_factory

    config = _everywhere({"max_iter": 1, "fallback": "piqp"})
    solver = generating_factory(config, tmp_path)("inner_v", 10)
    assert solver.backend == "compiled" and isinstance(solver, FallbackSolver)
