"""``simulate`` holds like the deployed agents when a solve fails with no plan left: the
vehicle brakes and the run ends, rather than flying the exhausted plan's fallback (campaigns,
which run ``simulate``, must not score landings that a deployed pair would abort)."""

import numpy as np

from dmpc_codegen.backends import solver_factory
from dmpc_codegen.sim.simulator import simulate

from .helpers.forced_failure import CONFIG, N, FailingAfter


def test_simulate_holds_and_ends_when_a_solve_fails_with_no_plan_left():
    good = 5
    python = solver_factory("python", CONFIG)

    def failing_usv(problem, horizon):
        solver = python(problem, horizon)
        return FailingAfter(solver, good) if problem == "distributed_usv" else solver

    result = simulate(CONFIG, "distributed", solvers=failing_usv)
    summary, rows = result.summary, result.rows
    assert summary.no_plan_holds == 1 and not summary.landed
    # The last good plan (solve `good`, step good − 1) carries N inputs: used up N steps later.
    hold_step = summary.steps - 1
    assert hold_step == good - 1 + N
    assert summary.qp_failures["usv"] == hold_step - (good - 1)
    held = rows[hold_step]
    limit = CONFIG.usv.max_acceleration
    expected = np.clip(-1.0 * np.array([held["usv_vx"], held["usv_vy"]]), -limit, limit)
    assert np.allclose([held["usv_a_x"], held["usv_a_y"]], expected)  # a = −k v, not the plan
    before = rows[hold_step - 1]
    assert not np.allclose([before["usv_a_x"], before["usv_a_y"]], expected)


def test_a_run_without_failures_never_holds():
    result = simulate(CONFIG, "distributed", backend="python")
    assert result.summary.no_plan_holds == 0
    assert result.summary.steps == len(result.rows) - 1
