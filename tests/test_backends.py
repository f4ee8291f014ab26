"""Solver backends: the same contract on every library, and no failure passes as a solution."""

from __future__ import annotations

import copy
import shutil

import numpy as np
import pytest

from dmpc_codegen.agents import AGENTS, ROLES, agent_class, required_solvers
from dmpc_codegen.agents.planner import Planner
from dmpc_codegen.backends import BACKENDS as NAMES
from dmpc_codegen.backends import SolveResult, Solver, SolveStatus, make_solver
from dmpc_codegen.backends.validation import invalid_data
from dmpc_codegen.bench.qp_scaling import format_markdown, objective, perturbed_thetas, scaling_table
from dmpc_codegen.config import SolverParams, load_config
from dmpc_codegen.errors import ThetaError
from dmpc_codegen.problems import PROBLEM_NAMES, build_problem
from dmpc_codegen.qp import INFINITY, QPData

N = 8
CONFIG = load_config("configs/paper.yaml")
needs_cmake = pytest.mark.skipif(shutil.which("cmake") is None, reason="needs CMake")
WARM_STARTED = ["python", pytest.param("compiled", marks=[pytest.mark.slow, needs_cmake])]
"""The OSQP backends (warm-started); PIQP's interior point method has no warm start."""
BACKENDS = [*WARM_STARTED, "piqp"]


@pytest.fixture(scope="module")
def compiled_dir(tmp_path_factory):
    from dmpc_codegen.codegen import generate_solvers

    out = tmp_path_factory.mktemp("generated")
    generate_solvers(CONFIG, [("distributed_usv", N), ("vertical", N)], out, jobs=2,
                     c_test=False)
    return out


PLAIN_RHO = SolverParams(adaptive_rho=False, shift_warm_start=False, max_iter=200)
"""Fixed ρ: a solve's iterations then depend on its warm start only."""


@pytest.fixture(scope="module")
def compiled_plain_rho_dir(tmp_path_factory):
    from dmpc_codegen.codegen.pipeline import generate_solver

    out = tmp_path_factory.mktemp("generated_plain_rho")
    generate_solver(build_problem("vertical", CONFIG, N), PLAIN_RHO, out, jobs=2)
    return out


@pytest.fixture
def solver_for(request):
    def make(backend: str, qp, settings=CONFIG.solver):
        if backend == "compiled":
            folder = "compiled_dir" if settings is CONFIG.solver else "compiled_plain_rho_dir"
            return make_solver(backend, qp, settings,
                               generated_dir=request.getfixturevalue(folder))
        return make_solver(backend, qp, settings)
    return make


# ── the Solver contract ─────────────────────────────────────────────────────────────────

@pytest.mark.parametrize("backend", BACKENDS)
def test_every_backend_is_a_solver(backend, solver_for):
    qp = build_problem("distributed_usv", CONFIG, N)
    solver = solver_for(backend, qp)
    assert isinstance(solver, Solver) and solver.backend == backend and solver.qp is qp
    result = solver.solve(qp.nominal_theta())
    assert result.status is SolveStatus.SOLVED and result.z.shape == (qp.n,)
    solver.shift_warm_start(1)  # part of the contract on every backend
    assert solver.solve(qp.nominal_theta()).ok


def test_cli_backend_choices_are_the_registry():
    from dmpc_codegen.cli import main

    def commands(group, path=()):
        for name in group.list_commands(None):
            command = group.get_command(None, name)
            yield from (commands(command, path + (name,)) if hasattr(command, "commands")
                        else [(path + (name,), command)])

    choices = {path: tuple(p.type.choices) for path, command in commands(main)
               for p in command.params if p.name == "backend"}
    assert len(choices) >= 5 and set(choices.values()) == {tuple(NAMES)}, choices


class _Stub:
    """A solver that records what the Planner asks of it."""

    backend = "stub"

    def __init__(self, qp, results):
        self.qp, self.results, self.shifts = qp, list(results), []

    def solve(self, theta):
        return self.results.pop(0)

    def shift_warm_start(self, steps):
        self.shifts.append(steps)


def test_planner_shifts_the_warm_start_by_the_steps_elapsed():
    qp = build_problem("vertical", CONFIG, N)
    z = np.zeros(qp.n)
    solver = _Stub(qp, [SolveResult(z, SolveStatus.SOLVED, 1, 0.0)] * 4)
    planner = Planner(solver)
    theta = dict(x0=np.array([5.0, 0.0]), d=np.full(N + 1, 0.2), b=np.ones(N + 1))
    for step in (3, 4, 6, 6):
        planner.solve(step, **theta)
    assert solver.shifts == [1, 2]  # none before the first solve, none for 0 steps


@pytest.mark.parametrize("algorithm", list(AGENTS))
@pytest.mark.parametrize("role", ROLES)
def test_required_solvers_are_the_solvers_each_agent_builds(algorithm, role):
    """The one declaration `generate --algorithm` and `check` use matches construction."""
    from dmpc_codegen.agents import make_agent

    asked = []

    def factory(name, horizon):
        asked.append((name, horizon))
        return _Stub(None, [])

    agent = make_agent(role, CONFIG, factory, algorithm)
    agent.close()
    assert asked == agent_class(role, algorithm).required_solvers(CONFIG)
    assert set(asked) <= set(required_solvers(algorithm, CONFIG))


# ── warm start after a failed solve ─────────────────────────────────────────────────────

@pytest.mark.parametrize("backend", WARM_STARTED)
def test_failed_iterate_is_never_the_next_warm_start(backend, solver_for):
    """After a MAX_ITER solve the next one starts from the last good solution: it takes the
    iterations of a solver that never failed (5), not those from the failed iterate (200)."""
    qp = build_problem("vertical", CONFIG, N)
    good = qp.pack_theta(x0=np.array([5.0, 0.0]), d=np.full(N + 1, 0.2), b=np.ones(N + 1))
    hard = qp.pack_theta(x0=np.array([5.0, -30.0]), d=np.full(N + 1, 0.2), b=np.ones(N + 1))
    recovering, reference = (solver_for(backend, qp, PLAIN_RHO) for _ in range(2))
    assert recovering.solve(good).ok and reference.solve(good).ok
    failed = recovering.solve(hard)
    assert failed.status is SolveStatus.MAX_ITER and failed.z is None
    again, expected = recovering.solve(good), reference.solve(good)
    assert again.ok and again.iterations == expected.iterations < PLAIN_RHO.max_iter / 10
    np.testing.assert_allclose(again.z, expected.z, atol=10 * PLAIN_RHO.eps_abs)


# ── θ packing ───────────────────────────────────────────────────────────────────────────

@pytest.mark.parametrize("x0, message", [
    ("high", "theta.x0: expected numbers of shape (2,), got str 'high'"),
    ([[1.0], [2.0, 3.0]],
     "theta.x0: expected numbers of shape (2,), got list [[1.0], [2.0, 3.0]]"),
    ([1.0, float("nan")], "theta.x0: entries must be finite, got nan at index 1"),
    ([1.0, 2.0, 3.0], "theta.x0: expected shape (2,), got (3,)"),
])
def test_pack_theta_raises_theta_error(x0, message):
    qp = build_problem("vertical", CONFIG, N)
    with pytest.raises(ThetaError) as error:
        qp.pack_theta(x0=x0, d=np.zeros(N + 1), b=np.ones(N + 1))
    assert str(error.value) == message


def test_unpack_of_a_wrong_size_vector_raises_theta_error():
    qp = build_problem("vertical", CONFIG, N)
    with pytest.raises(ThetaError, match=f"vertical: a solution z has {qp.n} entries, got"):
        qp.unpack(np.zeros(qp.n + 1))
    with pytest.raises(ThetaError, match=f"theta: expected {qp.theta_layout.size} entries"):
        qp.theta_layout.unpack(np.zeros(3))


# ── a rejected update is a failed solve ─────────────────────────────────────────────────

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("position", [1.0e31, -1.0e31, INFINITY, -INFINITY])
def test_rejected_update_reports_failed(backend, position, solver_for):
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
def test_non_convex_P_update_reports_failed(backend, solver_for):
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
def test_invalid_qp_data_is_named(data, message):
    assert message in invalid_data(data)


def test_infinite_bounds_and_equalities_are_valid():
    assert invalid_data(_data(l=(-INFINITY, 3.0), u=(INFINITY, 3.0), Px=(1.0, 2.0))) is None


def test_project_infinity_is_osqps():
    import osqp

    assert osqp.OSQP().constant("OSQP_INFTY") == INFINITY


def _escaped_validation(config, usv_position):
    """The config with a USV position its schema refuses (configs bound
    positions): the solvers must refuse it on their own, whatever the config allows."""
    config = copy.deepcopy(config)
    usv = config.initial.usv
    object.__setattr__(usv, "position", type(usv.position)(usv_position))
    object.__setattr__(config, "horizon", 20)
    object.__setattr__(config, "duration_s", 5.0)
    return config


def test_unrepresentable_boat_is_never_landed_on():
    """Before the fix the UAV descended onto the nominal θ's boat (min margin −3.95 m)."""
    from dmpc_codegen.sim.simulator import simulate

    result = simulate(_escaped_validation(CONFIG, [1.0e31, 0.0]), "distributed", "python")
    summary = result.summary
    steps = summary["steps"]
    assert summary["qp_failures"]["usv"] == steps and summary["qp_failures"]["uav"] >= steps
    heights = [row["uav_h"] for row in result.rows]
    assert min(heights) >= CONFIG.initial.uav.position[2] - 1e-3  # held, never descended
    assert summary["safety_violation_steps"] == 0 and not summary["landed"]


# ── PIQP: a second library behind the same contract───────────────────────────────────

TIGHT = SolverParams(eps_abs=1e-8, eps_rel=1e-8, max_iter=200000, polish=True)


@pytest.mark.parametrize("name", PROBLEM_NAMES)
def test_piqp_agrees_with_osqp_on_each_problem(name):
    qp = build_problem(name, CONFIG, N)
    osqp_solver, piqp_solver = (make_solver(b, qp, TIGHT) for b in ("python", "piqp"))
    for theta in perturbed_thetas(qp, 3, seed=1):
        a, b = osqp_solver.solve(theta), piqp_solver.solve(theta)
        assert a.status is b.status is SolveStatus.SOLVED
        f_a, f_b = objective(qp, theta, a.z), objective(qp, theta, b.z)
        assert abs(f_a - f_b) <= 1e-6 * max(1.0, abs(f_a))
        np.testing.assert_allclose(b.z, a.z, atol=1e-4 * max(1.0, np.abs(a.z).max()))
        assert b.objective == pytest.approx(f_b, rel=1e-9, abs=1e-9)  # PIQP's own value


def test_bench_qp_rows_compare_the_libraries_per_problem():
    rows = scaling_table(["vertical", "inner_v"], [N], CONFIG, ("python", "piqp"), solves=8)
    for row in rows:
        osqp_run, piqp_run = row["backends"]["python"], row["backends"]["piqp"]
        assert osqp_run["failures"] == piqp_run["failures"] == 0
        assert osqp_run["objective_gap"] == 0.0  # the reference column
        assert piqp_run["objective_gap"] < 1e-2  # OSQP stops at eps 1e-3
        assert piqp_run["median_iterations"] >= 1
    table = format_markdown(rows)
    assert "| python solve (ms) | python iterations | piqp solve (ms) |" in table
    assert table.count("\n") == 1 + len(rows)


def test_piqp_status_mapping():
    import piqp

    from dmpc_codegen.backends.piqp_solver import piqp_status

    usable = {s for s in piqp.Status.__members__.values() if piqp_status(s).usable}
    assert usable == {piqp.Status.PIQP_SOLVED}
    assert piqp_status(piqp.Status.PIQP_NUMERICS) is SolveStatus.FAILED
    assert piqp_status(piqp.Status.PIQP_MAX_ITER_REACHED) is SolveStatus.MAX_ITER


@pytest.mark.parametrize("name", PROBLEM_NAMES)
def test_declared_equality_rows_are_x0_and_the_dynamics(name):
    """Any trajectory of the model x_{k+1} = A x_k + B u_k from x0 meets the declared rows
    with equality, and they are equalities (l = u) in the data."""
    qp = build_problem(name, CONFIG, N)
    spec, eq = qp.spec, qp.equality_rows
    assert eq == slice(0, (N + 1) * spec.nx)
    data = qp.evaluate(qp.nominal_theta())
    np.testing.assert_array_equal(data.l[eq], data.u[eq])
    w = np.random.default_rng(0).normal(0, 1, (N + 1, spec.nw))
    w[0, :spec.nx] = data.l[:spec.nx]
    for k in range(N):
        w[k + 1, :spec.nx] = spec.A @ w[k, :spec.nx] + spec.B @ w[k, spec.nx:spec.nx + spec.nu]
    np.testing.assert_allclose(qp.A[eq] @ w.ravel(), data.l[eq], atol=1e-9)


def test_declared_equality_with_unequal_bounds_is_invalid():
    qp = build_problem("inner_v", CONFIG, N)
    data = qp.evaluate(qp.nominal_theta())
    data.u[1] += 1.0
    assert invalid_data(data) is None  # on its own a valid inequality ...
    assert "row 1 is an equality (x0 or dynamics)" in invalid_data(data, qp)  # ... not here


def test_piqp_lands_like_osqp():
    from dmpc_codegen.sim.simulator import simulate

    config = load_config("configs/scenarios/nominal.yaml")
    runs = {b: simulate(config, "distributed", b).summary for b in ("python", "piqp")}
    assert runs["piqp"]["landed"] and runs["piqp"]["safety_violation_steps"] == 0
    assert runs["piqp"]["qp_failures"] == {"uav": 0, "usv": 0}
    assert abs(runs["piqp"]["landing_time_s"] - runs["python"]["landing_time_s"]) <= 0.1


def test_cli_bench_qp_prints_the_libraries_side_by_side():
    from click.testing import CliRunner

    from dmpc_codegen.cli import main
    from dmpc_codegen.cli.bench import bench_qp

    runner = CliRunner()
    result = runner.invoke(main, ["bench", "qp", "--problems", "inner_v", "--horizons", "6,12",
                                  "--solves", "4"])
    assert result.exit_code == 0, result.output
    rows = [line for line in result.output.splitlines() if line.startswith("| inner_v |")]
    assert [row.split("|")[2].strip() for row in rows] == ["6", "12"]
    assert "piqp objective gap" in result.output
    bad = runner.invoke(main, ["bench", "qp", "--backends", "python,gurobi"])
    assert bad.exit_code == 2 and "--backends: unknown backend 'gurobi' in 'python,gurobi'" in bad.output
    assert all(p.help for p in bench_qp.params if p.param_type_name == "option")
