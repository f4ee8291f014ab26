"""bench horizon: the search logic, the condensed baseline's optimum, the quick CLI run."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from dmpc_codegen.backends import InterpretedSolver, SolveStatus
from dmpc_codegen.bench.condensed import CondensedSolver, prediction_matrices
from dmpc_codegen.bench.search import find_max_horizon
from dmpc_codegen.cli import main
from dmpc_codegen.config import SolverParams
from dmpc_codegen.problems import PROBLEM_NAMES, build_problem

from .helpers.problems import CONFIG, PRECISE, random_theta
from .helpers.reference import solve_reference


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


@pytest.mark.parametrize("true_max", [2, 3, 49, 50, 51, 777, 1234, 99_999])
def test_search_finds_the_threshold_of_a_monotone_cost(true_max):
    calls = []

    def meets(n):
        calls.append(n)
        return 1e-3 * n <= 1e-3 * true_max  # fake iteration time, linear in N

    result = find_max_horizon(meets, start=50, floor=2, cap=100_000, tolerance=0.0)
    assert result.max_n == true_max
    assert len(calls) == len(set(calls))  # nothing evaluated twice
    assert len(calls) < 2 * np.log2(100_000) + 2
    lo, hi = result.bracket
    assert lo == true_max and (hi is None or hi == true_max + 1)


def test_search_tolerance_cap_floor_and_budget():
    result = find_max_horizon(lambda n: n <= 1000, start=50, tolerance=0.05)
    assert 1000 / 1.05 <= result.max_n <= 1000
    assert result.bracket[1] - result.bracket[0] <= 0.05 * result.max_n
    capped = find_max_horizon(lambda n: True, start=50, cap=300)
    assert capped.max_n == 300 and capped.capped
    assert [n for n, _ in capped.evaluations] == [50, 100, 200, 300]
    none = find_max_horizon(lambda n: False, start=50, floor=5)
    assert none.max_n is None and none.evaluations[-1] == (5, False)
    clock = FakeClock()

    def slow(n):
        clock.now += 10.0
        return n <= 5000

    budget = find_max_horizon(slow, start=50, budget_s=35, clock=clock)
    assert budget.budget_exhausted and budget.max_n == 400 and len(budget.evaluations) == 4


def test_search_noise_is_tolerated():
    # Non-monotone outcomes (timing noise) still give an N that met the criterion.
    outcomes = {n: (n <= 700 and n != 400) for n in range(1, 5000)}
    result = find_max_horizon(outcomes.__getitem__, start=50, cap=4999, tolerance=0.0)
    assert outcomes[result.max_n]


def test_prediction_matrices():
    A, B = np.array([[1.0, 0.1], [0.0, 0.9]]), np.array([[0.0], [0.1]])
    Phi, Lam = prediction_matrices(A, B, 4)
    rng = np.random.default_rng(0)
    x0, u = rng.normal(size=2), rng.normal(size=5)
    x = [x0]
    for k in range(4):
        x.append(A @ x[-1] + B @ u[k:k + 1])
    np.testing.assert_allclose(Phi @ x0 + Lam @ u, np.concatenate(x), atol=1e-14)


@pytest.mark.parametrize("name", PROBLEM_NAMES)
def test_condensed_optimum_equals_sparse_and_reference(name):
    N = 12
    qp = build_problem(name, CONFIG, N)
    sparse, condensed = InterpretedSolver(qp, PRECISE), CondensedSolver(qp, PRECISE)
    for seed in range(2):
        theta = random_theta(name, np.random.default_rng(100 + seed))
        packed = qp.pack_theta(**theta)
        a, b = sparse.solve(packed), condensed.solve(packed)
        assert a.status == b.status == SolveStatus.SOLVED
        np.testing.assert_allclose(b.z, a.z, atol=1e-5)
        ours = qp.unpack(b.z)
        for key, value in solve_reference(name, CONFIG, N, theta).items():
            np.testing.assert_allclose(ours[key], value, atol=1e-3, rtol=1e-3, err_msg=key)


def test_the_condensed_baseline_is_the_papers_problem_whatever_the_sparse_entries():
    from dmpc_codegen.bench.condensed import condensed_factory

    entry = {"relax_initial_rows": True, "height_gate": "bounds", "max_iter": 20,
             "fallback": "piqp"}
    config = CONFIG.with_overrides({"solver.problems.vertical": entry})
    baseline = condensed_factory(config)("vertical", 12)
    paper = build_problem("vertical", CONFIG, 12)
    assert baseline.qp.n == paper.n and (baseline.qp.A != paper.A).nnz == 0
    theta = paper.nominal_theta()
    assert np.array_equal(baseline.qp.evaluate(theta).l, paper.evaluate(theta).l)
    assert baseline.settings.max_iter == CONFIG.solver.max_iter


def test_targets_sweeps_only_the_named_targets(tmp_path):
    out = tmp_path / "bench"
    result = CliRunner().invoke(main, ["bench", "horizon", "--quick", "--algorithms",
                                       "distributed,cascade", "--targets", "cascade_outer",
                                       "--baseline", "none", "--warm-start", "shifted",
                                       "--out", str(out)])
    assert result.exit_code == 0, result.output
    data = json.loads((out / "horizon.json").read_text())
    assert [(r["key"], r["formulation"]) for r in data["results"]] == \
        [("cascade_outer", "sparse+shift")]


def test_an_unknown_target_is_a_usage_error():
    result = CliRunner().invoke(main, ["bench", "horizon", "--quick", "--targets", "outer"])
    assert result.exit_code == 2 and "unknown target 'outer'" in result.output


def test_a_target_of_no_chosen_algorithm_is_a_usage_error(tmp_path):
    """It would sweep nothing and write an empty table with exit status 0."""
    out = tmp_path / "bench"
    result = CliRunner().invoke(main, ["bench", "horizon", "--quick", "--algorithms",
                                       "centralized", "--targets", "cascade_outer",
                                       "--baseline", "none", "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert "--targets" in result.output and "'cascade_outer'" in result.output
    assert not out.exists()


def test_quick_mode_end_to_end(tmp_path):
    out = tmp_path / "bench"
    result = CliRunner().invoke(main, ["bench", "horizon", "--quick", "--out", str(out)])
    assert result.exit_code == 0, result.output
    data = json.loads((out / "horizon.json").read_text())
    keys = {(r["key"], r["formulation"]) for r in data["results"]}
    assert keys == {(k, f) for k in ("centralized", "distributed", "cascade_inner", "cascade_outer")
                    for f in ("sparse", "sparse+shift", "condensed")}
    for r in data["results"]:
        assert r["evaluations"] and r["paper_n"] > 0
        assert r["max_n"] is None or r["max_n"] >= 2
        if r["key"] == "distributed" and r["formulation"] != "condensed":
            for e in r["evaluations"]:
                its = e["qp_iterations"]
                assert set(its) == {"distributed_uav", "distributed_usv", "vertical"}
                assert all(1 <= s["mean"] <= s["max"] for s in its.values())
    assert set(data["fig5"]) == {"sparse", "condensed"}
    table = (out / "horizon.md").read_text()
    assert "| centralized | condensed |" in table and "× condensed" in table
    for png in ("horizon_scaling.png", "fig5_histogram.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"


def test_bad_algorithm_is_a_one_line_error(tmp_path):
    result = CliRunner().invoke(main, ["bench", "horizon", "--quick", "--algorithms", "fast",
                                       "--out", str(tmp_path)])
    assert result.exit_code == 2 and "--algorithms" in result.output


def test_shifted_warm_start_keeps_the_optimum_and_saves_iterations():
    from dmpc_codegen.agents.planner import Planner
    from dmpc_codegen.backends.warm_start import shift_iterate

    N = 40
    qp = build_problem("vertical", CONFIG, N)
    tight = dict(eps_abs=1e-6, eps_rel=1e-6, max_iter=100000)
    plain = InterpretedSolver(qp, SolverParams(**tight, shift_warm_start=False))
    shifted = InterpretedSolver(qp, SolverParams(**tight, shift_warm_start=True))
    planners = Planner(plain), Planner(shifted)
    iterations = np.zeros(2)
    for step in range(15):  # a descent over the deck: the horizon recedes one step each time
        theta = {"x0": np.array([3.0 - 0.1 * step, -0.5]), "d": np.full(N + 1, 0.2),
                 "b": np.ones(N + 1)}
        plans = [p.solve(step, **theta) for p in planners]
        np.testing.assert_allclose(plans[0].u, plans[1].u, atol=5e-3)
        iterations += [p.last_result.iterations for p in planners]
    assert iterations[1] < iterations[0]
    z, y = np.arange(qp.n, dtype=float), np.arange(qp.m, dtype=float)
    z1, y1 = shift_iterate(qp, z, y, 1)
    nw = qp.spec.nw
    np.testing.assert_array_equal(z1[:-nw], z[nw:])
    np.testing.assert_array_equal(z1[-nw:], z[-nw:])
    assert y1.shape == y.shape


def test_cascade_sweeps_say_what_they_sweep():
    """A cascade needs N ≥ N_in: the inner sweep raises the outer N with it, the outer sweep
    lowers N_in below it, and the table's label says so."""
    from dmpc_codegen.bench.horizon import (HorizonSettings, Target, configure, fixed_horizons,
                                            format_table, sweep_description)
    from dmpc_codegen.config import load_config

    config, settings = load_config("configs/scenarios/nominal.yaml"), HorizonSettings()
    inner, outer = Target("cascade", "inner"), Target("cascade", "outer")
    held = fixed_horizons(inner, config, settings, quick=False)
    assert held == {"outer_horizon": 170}
    assert configure(config, inner, 120, settings, held).outer_horizon == 170
    wide = configure(config, inner, 400, settings, held)
    assert (wide.inner_horizon, wide.outer_horizon) == (400, 400)
    assert sweep_description(inner, held) == "N_in, outer N = max(170, N_in)"
    held = fixed_horizons(outer, config, settings, quick=False)
    short = configure(config, outer, 40, settings, held)
    assert (short.inner_horizon, short.outer_horizon) == (40, 40)
    assert sweep_description(outer, held) == "outer N, N_in = min(60, N)"
    row = {"algorithm": "cascade", "label": "cascade (outer)", "fixed": held, "sweeps": sweep_description(outer, held),
           "formulation": "sparse", "quantity": "outer", "max_n": 900, "capped": False,
           "budget_exhausted": False, "paper_n": 340, "at_max": None}
    assert "| cascade (outer) (outer N, N_in = min(60, N)) | sparse |" in format_table([row], "python")


def test_outputs_are_replaced_whole_or_not_at_all(tmp_path, monkeypatch):
    """A failing figure leaves the previous figure and no partial file behind."""
    from dmpc_codegen.bench import horizon_plots
    from dmpc_codegen.bench.horizon import write_outputs

    data = {"results": [], "backend": "python", "rate_hz": 20.0, "deadline_ms": 50.0,
            "outer_budget_ms": 250.0, "settings": {"iterations": 100}, "fig5": {}}
    (tmp_path / "fig5_histogram.png").write_bytes(b"previous")

    def broken(data, path):
        path.write_bytes(b"half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(horizon_plots, "plot_fig5", broken)
    with pytest.raises(OSError, match="No space left"):
        write_outputs(data, tmp_path)
    assert (tmp_path / "fig5_histogram.png").read_bytes() == b"previous"
    assert "| algorithm |" in (tmp_path / "horizon.md").read_text()
    assert not [p.name for p in tmp_path.iterdir() if "partial" in p.name]


def test_a_target_sweep_starts_where_start_says_and_the_baseline_at_the_default(tmp_path):
    out = tmp_path / "bench"
    args = ["bench", "horizon", "--quick", "--algorithms", "distributed", "--warm-start",
            "shifted", "--out", str(out)]
    result = CliRunner().invoke(main, args + ["--start", "distributed=12"])
    assert result.exit_code == 0, result.output
    firsts = {r["formulation"]: r["evaluations"][0]["N"]
              for r in json.loads((out / "horizon.json").read_text())["results"]}
    assert firsts == {"sparse+shift": 12, "condensed": 8}
    for bad, message in (("cascade=10", "unknown target 'cascade'"),
                         ("distributed=x", "expected KEY=N with an integer N >= 2")):
        refused = CliRunner().invoke(main, args + ["--start", bad])
        assert refused.exit_code == 2 and message in refused.output


def test_the_cpu_clock_times_the_uav_solves_which_take_less_than_the_uav_step():
    import dataclasses

    from dmpc_codegen.backends import solver_factory
    from dmpc_codegen.bench.horizon import Target, evaluate, quick_settings
    from dmpc_codegen.config import load_config

    config = load_config("configs/scenarios/nominal.yaml")
    target = Target("distributed", "horizon")
    runs = {clock: evaluate(config, target, 12, lambda cfg: solver_factory("python", cfg),
                            dataclasses.replace(quick_settings(), iterations=40, clock=clock))
            for clock in ("wall", "cpu")}
    wall, cpu = (np.array(runs[c].uav_samples_ms) for c in ("wall", "cpu"))
    assert wall.size == cpu.size == 40 and np.all(cpu > 0)
    # The solves are part of the step: summed over 40 steps their CPU time is the smaller.
    assert cpu.sum() < wall.sum()
    assert runs["cpu"].usv_ms["mean"] > 0  # the USV's solve (distributed_usv) is counted
