"""Opt-in reformulations (solver.problems.<name>): same plan as the paper's QP, against an
independent dense solve; the structure each one promises (rows relaxed at stage 0 only, a
P that no longer depends on θ)."""

import numpy as np
import pytest

from dmpc_codegen.backends import InterpretedSolver
from dmpc_codegen.problems import build_problem
from dmpc_codegen.problems.formulations import RELAXED_BOUND

from .helpers.reference import solve_reference
from .test_problems import CONFIG, N, PRECISE, random_theta

ENTRIES = {"relaxed": {"relax_initial_rows": True}, "gated": {"height_gate": "bounds"},
           "both": {"relax_initial_rows": True, "height_gate": "bounds"}}


def _config(problem, entry):
    return CONFIG.with_overrides({f"solver.problems.{problem}": entry})


def _theta_outside_the_soft_bounds(rng):
    """(2) with x_0 below the speed bound and inside the touchdown row's forbidden zone."""
    d = rng.uniform(0, 1, N + 1)
    return {"x0": np.array([rng.uniform(0.1, 0.6), rng.uniform(-1.4, -1.05)]), "d": d,
            "b": (d < CONFIG.safety.d_s).astype(float)}


@pytest.mark.parametrize("problem,variant", [
    ("vertical", "relaxed"), ("vertical", "gated"), ("vertical", "both"),
    ("distributed_uav", "relaxed"), ("distributed_usv", "relaxed"), ("inner_v", "relaxed")])
def test_a_reformulated_problem_has_the_papers_optimal_plan(problem, variant):
    qp = build_problem(problem, _config(problem, ENTRIES[variant]), N)
    solver = InterpretedSolver(qp, PRECISE)
    rng = np.random.default_rng(5)
    draws = [random_theta(problem, rng) for _ in range(12)]
    if problem == "vertical":
        draws += [_theta_outside_the_soft_bounds(rng) for _ in range(6)]
    for theta in draws:
        result = solver.solve(qp.pack_theta(**theta))
        assert result.ok
        plan, reference = qp.unpack(result.z), solve_reference(problem, CONFIG, N, theta)
        for block in ("x", "u"):
            np.testing.assert_allclose(plan[block], reference[block], atol=1e-3, rtol=1e-3)


def test_relaxed_rows_are_the_stage0_state_rows_only():
    plain = build_problem("vertical", CONFIG, N)
    relaxed = build_problem("vertical", _config("vertical", ENTRIES["relaxed"]), N)
    theta = plain.pack_theta(**_theta_outside_the_soft_bounds(np.random.default_rng(1)))
    a, b = plain.evaluate(theta), relaxed.evaluate(theta)
    changed = np.flatnonzero((a.l != b.l) | (a.u != b.u))
    first = (N + 1) * plain.spec.nx  # stage 0's rows: w_cmd box, speed ×2, safety, touchdown, s ≥ 0
    assert changed.tolist() == [first + 1, first + 2, first + 3, first + 4]
    assert np.all(b.l[changed] == -RELAXED_BOUND) and np.all(b.u[changed] == RELAXED_BOUND)
    assert (relaxed.A != plain.A).nnz == 0 and np.array_equal(b.q, a.q)


def test_gating_by_bounds_makes_p_and_every_row_type_independent_of_b():
    qp = build_problem("vertical", _config("vertical", ENTRIES["gated"]), N)
    assert build_problem("vertical", CONFIG, N).p_depends_on_theta and not qp.p_depends_on_theta
    x0, d = np.array([3.0, -0.5]), np.linspace(3.0, 0.0, N + 1)
    gates = [np.zeros(N + 1), np.ones(N + 1), (d < CONFIG.safety.d_s).astype(float)]
    data = [qp.evaluate(qp.pack_theta(x0=x0, d=d, b=b)) for b in gates]
    equal = [np.flatnonzero(x.l == x.u) for x in data]  # OSQP's equality rows (ρ·1e3)
    assert all(np.array_equal(e, equal[0]) for e in equal)
    assert equal[0].tolist() == list(range(qp.n_equality))
