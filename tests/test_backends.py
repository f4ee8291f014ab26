"""Solver backends: the same contract on every library, and no failure passes as a solution."""

from __future__ import annotations

import copy
import shutil

import numpy as np
import pytest

from dmpc_codegen.backends import SolveStatus, make_solver
from dmpc_codegen.backends.validation import invalid_data
from dmpc_codegen.config import load_config
from dmpc_codegen.problems import build_problem
from dmpc_codegen.qp import INFINITY, QPData

N = 8
CONFIG = load_config("configs/paper.yaml")
needs_cmake = pytest.mark.skipif(shutil.which("cmake") is None, reason="needs CMake")
BACKENDS = ["python", pytest.param("compiled", marks=[pytest.mark.slow, needs_cmake])]


@pytest.fixture(scope="module")
def compiled_dir(tmp_path_factory):
    from dmpc_codegen.codegen import generate_solvers  # noqa: PLC0415

    out = tmp_path_factory.mktemp("generated")
    generate_solvers(CONFIG, [("distributed_usv", N), ("vertical", N)], out, jobs=2,
                     c_test=False)
    return out


@pytest.fixture
def solver_for(request):
    def make(backend: str, qp):
        if backend == "compiled":
            return make_solver(backend, qp, CONFIG.solver,
                               generated_dir=request.getfixturevalue("compiled_dir"))
        return make_solver(backend, qp, CONFIG.solver)
    return make


# ── H1: a rejected update is a failed solve ─────────────────────────────────────────────

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("position", [1.0e31, -1.0e31, INFINITY, -INFINITY])
def test_H1_rejected_update_reports_failed(backend, position, solver_for):
    """initial.usv.position: [1.0e+31, 0.0] reaches the USV's QP as x₀ (l = u = 1e31)."""
    qp = build_problem("distributed_usv", CONFIG, N)
    solver = solver_for(backend, qp)
    x0 = qp.theta_layout["x0"]
    nominal = qp.nominal_theta()
    assert solver.solve(nominal).ok
    hostile = nominal.copy()
    hostile[x0.offset] = position
    result = solver.solve(hostile)
    assert result.status is SolveStatus.FAILED and result.z is None and not result.ok
    # The next valid θ is solved as itself, not as stale data: its plan starts at its x₀.
    moved = nominal.copy()
    moved[x0.offset:x0.offset + x0.size] += [1.0, -2.0, 0.5, 0.0]
    after = solver.solve(moved)
    assert after.ok
    np.testing.assert_allclose(qp.unpack(after.z)["x"][0], moved[x0.offset:x0.offset + x0.size],
                               atol=1e-3)


@pytest.mark.parametrize("backend", BACKENDS)
def test_H1_non_convex_P_update_reports_failed(backend, solver_for):
    """b̄ enters P in problem (2): b̄ = −1000 makes P indefinite, which OSQP refuses to load."""
    qp = build_problem("vertical", CONFIG, N)
    solver = solver_for(backend, qp)
    theta = dict(x0=np.array([5.0, 0.0]), d=np.full(N + 1, 0.2))
    assert solver.solve(qp.pack_theta(b=np.ones(N + 1), **theta)).ok
    result = solver.solve(qp.pack_theta(b=np.full(N + 1, -1000.0), **theta))
    assert result.status is SolveStatus.FAILED and result.z is None
    again = solver.solve(qp.pack_theta(b=np.zeros(N + 1), **theta))
    assert again.ok


def _data(q=(0.0, 0.0), l=(-1.0, 0.0), u=(1.0, 0.0), Px=None) -> QPData:
    arrays = [np.array(v, dtype=float) for v in (q, l, u)]
    return QPData(*arrays, None if Px is None else np.array(Px, dtype=float))


@pytest.mark.parametrize("data, message", [
    (_data(q=(0.0, np.nan)), "q[1] = nan"),
    (_data(q=(INFINITY, 0.0)), "q[0] = 1e+30"),
    (_data(Px=(1.0, np.inf)), "P[1] = inf"),
    (_data(l=(-1.0e31, 0.0)), "l[0] = -1e+31 is beyond OSQP's infinity"),
    (_data(u=(1.0, np.nan)), "u[1] = nan is beyond"),
    (_data(l=(2.0, 0.0)), "l[0] = 2.0 > u[0] = 1.0"),
    (_data(l=(-1.0, INFINITY), u=(1.0, INFINITY)), "row 1 is fixed at 1e+30"),
])
def test_H1_invalid_qp_data_is_named(data, message):
    assert message in invalid_data(data)


def test_H1_infinite_bounds_and_equalities_are_valid():
    assert invalid_data(_data(l=(-INFINITY, 3.0), u=(INFINITY, 3.0), Px=(1.0, 2.0))) is None


def test_H1_project_infinity_is_osqps():
    import osqp  # noqa: PLC0415

    assert osqp.OSQP().constant("OSQP_INFTY") == INFINITY


def _escaped_validation(config, usv_position):
    """The config with a USV position its schema should refuse (issue 9 H1 asks configs to
    bound positions): the solvers must refuse it on their own, whatever the config allows."""
    config = copy.deepcopy(config)
    usv = config.initial.usv
    object.__setattr__(usv, "position", type(usv.position)(usv_position))
    object.__setattr__(config, "horizon", 20)
    object.__setattr__(config, "duration_s", 5.0)
    return config


def test_H1_unrepresentable_boat_is_never_landed_on():
    """Before the fix the UAV descended onto the nominal θ's boat (min margin −3.95 m)."""
    from dmpc_codegen.sim.simulator import simulate  # noqa: PLC0415

    result = simulate(_escaped_validation(CONFIG, [1.0e31, 0.0]), "distributed", "python")
    summary = result.summary
    steps = summary["steps"]
    assert summary["qp_failures"]["usv"] == steps and summary["qp_failures"]["uav"] >= steps
    heights = [row["uav_h"] for row in result.rows]
    assert min(heights) >= CONFIG.initial.uav.position[2] - 1e-3  # held, never descended
    assert summary["safety_violation_steps"] == 0 and not summary["landed"]
