"""Agent pieces: the shift formula, the link, commands, and the failed-QP fallback."""

import numpy as np
import pytest

from dmpc_codegen.agents import UAVMeasurement
from dmpc_codegen.agents.distributed import DistributedUAV
from dmpc_codegen.agents.messages import OtherPlan, TrajectoryMessage, shift_trajectory
from dmpc_codegen.backends import SolveResult, SolveStatus, solver_factory
from dmpc_codegen.config import CommsParams, Dropout, VerticalParams, load_config
from dmpc_codegen.models import GRAVITY, attitude_commands
from dmpc_codegen.sim.channel import SimulatedChannel
from .helpers.recording import recording_solvers


def test_shift_formula():
    x = np.arange(6.0)[:, None]  # N = 5
    np.testing.assert_array_equal(shift_trajectory(x, 2).ravel(), [2, 3, 4, 5, 5, 5])
    np.testing.assert_array_equal(shift_trajectory(x, 0).ravel(), x.ravel())
    np.testing.assert_array_equal(shift_trajectory(x, 9, length=3).ravel(), [5, 5, 5])


def test_other_plan_shifts_by_elapsed_iterations_and_ignores_old():
    plan = OtherPlan(np.array([1.0, 2.0, 0.0, 0.0]))
    np.testing.assert_array_equal(plan.predict(7, 3), np.tile([1.0, 2.0, 0, 0], (3, 1)))
    traj = np.arange(20.0).reshape(5, 4)
    plan.update([TrajectoryMessage("usv", 10, traj)])
    np.testing.assert_array_equal(plan.predict(11, 5)[0], traj[1])
    plan.update([TrajectoryMessage("usv", 9, traj * 0)])  # older: ignored
    np.testing.assert_array_equal(plan.predict(12, 2), traj[2:4])


def test_link_dropout_loss_and_delay():
    comms = CommsParams(dropouts=[Dropout(start_s=1.0, duration_s=0.5)], loss_probability=0.0, delay_steps=2)
    link = SimulatedChannel(comms, 0.05, np.random.default_rng(0))
    link.send("a", 0)
    assert link.receive(2) == [] and link.receive(3) == ["a"]
    assert not link.send("b", 20) and not link.send("c", 29) and link.send("d", 30)
    assert (link.counters.sent, link.counters.lost) == (4, 2)
    lossy = SimulatedChannel(CommsParams(loss_probability=0.3), 0.05, np.random.default_rng(5))
    lost = sum(not lossy.send(i, i) for i in range(4000))
    assert 0.27 < lost / 4000 < 0.33


def test_attitude_formula():
    v = VerticalParams()
    roll, pitch = attitude_commands(np.array([2.0, -1.0]), 0.5, 0.1, v)
    thrust = GRAVITY + (v.k_w * 0.5 - 0.1) / v.tau_w
    assert pitch == pytest.approx(np.arctan(2.0 / thrust))
    assert roll == pytest.approx(np.arctan(1.0 / thrust))


class FailingAfter:
    """Wraps a solver; every solve after the first ``good`` ones reports FAILED."""

    def __init__(self, solver, good):
        self.solver, self.qp, self.good = solver, solver.qp, good

    def solve(self, theta):
        self.good -= 1
        if self.good >= 0:
            return self.solver.solve(theta)
        return SolveResult(None, SolveStatus.FAILED, 0, 0.0)

    def shift_warm_start(self, steps):
        self.solver.shift_warm_start(steps)


def test_failed_qp_falls_back_to_shifted_plan():
    config = load_config("configs/scenarios/nominal.yaml").with_overrides({"horizon": 20})
    base = solver_factory("python", config)
    uav = DistributedUAV(config, lambda name, n: FailingAfter(base(name, n), 1))
    measured = UAVMeasurement(np.zeros(4), np.array([7.0, 0.0]))
    first = uav.step(0, measured, [])
    plan = uav.horizontal.previous
    second = uav.step(1, measured, [])
    assert uav.counters()["qp_failures"] == 2  # horizontal and vertical failed at step 1
    np.testing.assert_array_equal(second.command[:2], plan.u[1])
    assert not np.array_equal(second.command[:2], first.command[:2])
    np.testing.assert_array_equal(second.outbox[0].trajectory, shift_trajectory(plan.x, 1))


def test_cascade_uses_outer_result_exactly_c_steps_after_start():
    from dmpc_codegen.agents.cascade import CascadeUAV

    config = load_config("configs/scenarios/nominal.yaml").with_overrides(
        {"outer_horizon": 30, "inner_horizon": 10, "outer_period": 5})
    uav = CascadeUAV(config, solver_factory("python", config))
    measured = UAVMeasurement(np.array([0.0, 0.0, 0.5, 0.0]), np.array([7.0, 0.0]))
    starts, sent = [], []
    try:
        for k in range(16):
            out = uav.step(k, measured, [])
            starts.append(uav.ref_h.start_step)
            sent += [(k, m.start_step) for m in out.outbox]
    finally:
        uav.close()
    assert starts == [(k // 5) * 5 for k in range(16)]
    assert sent == [(0, 0), (5, 5), (10, 10), (15, 15)]  # the reference goes out every c steps
    assert len(uav.counters()["outer_compute_s"]) == 3


def test_outer_loop_in_real_time_drops_a_late_result_once():
    import threading

    from dmpc_codegen.agents.outer_loop import OuterLoop

    release = threading.Event()
    loop = OuterLoop(lambda x: (release.wait(5), x)[1], period=5, sample_time=0.01, realtime=True)
    try:
        loop.submit(5, "slow")
        assert loop.collect(4) is None and loop.budget_misses == 0  # not due yet
        assert loop.collect(5) is None and loop.budget_misses == 1  # due, not done: dropped
        loop.submit(10, "blocked")  # the abandoned job still runs: nothing new starts
        assert loop.pending is None
        release.set()
        loop.running.result(5)
        loop.submit(15, "fast")
        loop.running.result(5)
        assert loop.collect(15) == "fast" and loop.budget_misses == 1
    finally:
        release.set()
        loop.close()


def test_outer_loop_in_simulation_always_uses_the_result_and_counts_overruns():
    import time as _time

    from dmpc_codegen.agents.outer_loop import OuterLoop

    loop = OuterLoop(lambda x: (_time.sleep(0.08), x)[1], period=5, sample_time=0.01,
                     realtime=False)
    try:
        loop.submit(5, "late")
        assert loop.collect(5) == "late" and loop.budget_misses == 1  # 80 ms > 5 · 10 ms
    finally:
        loop.close()


def test_distributed_uav_shifts_the_usv_plan_by_the_transport_delay():
    config = load_config("configs/scenarios/nominal.yaml").with_overrides({"horizon": 10})
    solvers, recorders = recording_solvers(config)
    uav = DistributedUAV(config, solvers)
    plan = np.column_stack([np.linspace(-6, 0, 11), np.full(11, 6.0), np.ones(11), np.zeros(11)])
    measured = UAVMeasurement(np.zeros(4), np.array([7.0, 0.0]))
    uav.step(7, measured, [TrajectoryMessage("usv", 6, plan)])  # sent at 6, used at 7
    x_other = recorders["distributed_uav"].thetas[-1]["x_other"]
    np.testing.assert_array_equal(x_other, shift_trajectory(plan, 1))
    d = recorders["vertical"].thetas[-1]["d"]
    x_h = uav.horizontal.previous.x
    np.testing.assert_allclose(d, np.hypot(*(x_h[:, :2] - x_other[:, :2]).T))


def test_centralized_uav_predicts_the_usv_with_the_inputs_it_sent():
    from dmpc_codegen.agents.centralized import CentralizedUAV, CentralizedUSV
    from dmpc_codegen.agents.messages import StateMessage
    from dmpc_codegen.models import usv

    config = load_config("configs/scenarios/nominal.yaml").with_overrides({"horizon": 10})
    solvers, recorders = recording_solvers(config)
    uav = CentralizedUAV(config, solvers)
    boat = CentralizedUSV(config)
    x_b = np.array([-6.0, 6.0, 1.0, 0.0])
    measured = UAVMeasurement(np.zeros(4), np.array([7.0, 0.0]))
    out = uav.step(5, measured, [StateMessage("usv", 4, x_b)])
    sent = out.outbox[0]
    assert sent.step == 6  # the input is for the step at which the USV applies it
    # The USV applies it at step 6 only; the state of step 4 is moved on twice.
    assert np.array_equal(boat.step(5, x_b, [sent]).command, np.zeros(2))
    np.testing.assert_array_equal(boat.step(6, x_b, [sent]).command, sent.input)
    uav.step(7, measured, [])
    model = usv(config)
    expected = model.step(model.step(model.step(x_b, np.zeros(2)), np.zeros(2)), sent.input)
    np.testing.assert_allclose(recorders["centralized"].thetas[-1]["x0_b"], expected)


def test_plan_relaxation_blends_each_new_plan_with_the_shifted_previous_one():
    from dmpc_codegen.agents.relaxation import RelaxedOtherPlan

    plan = RelaxedOtherPlan(np.zeros(4), alpha=0.25)
    first = np.arange(20.0).reshape(5, 4)
    plan.update([TrajectoryMessage("usv", 3, first)])
    np.testing.assert_array_equal(plan.predict(3, 5), first)  # nothing to relax against yet
    second = np.full((5, 4), 100.0)
    plan.update([TrajectoryMessage("usv", 5, second)])
    shifted = first[[2, 3, 4, 4, 4]]  # the previous plan moved to step 5
    np.testing.assert_allclose(plan.predict(5, 5), 0.25 * second + 0.75 * shifted)
    plan.update([TrajectoryMessage("usv", 4, first)])  # older than the current: ignored
    np.testing.assert_allclose(plan.predict(5, 5), 0.25 * second + 0.75 * shifted)
    exact = RelaxedOtherPlan(np.zeros(4), alpha=1.0)
    exact.update([TrajectoryMessage("usv", 3, first), TrajectoryMessage("usv", 5, second)])
    np.testing.assert_array_equal(exact.predict(5, 5), second)  # α = 1: the paper


def test_plan_relaxation_must_be_in_the_unit_interval():
    from dmpc_codegen.config import config_from_dict
    from dmpc_codegen.errors import ConfigError

    for bad in (0.0, 1.5, -0.2):
        with pytest.raises(ConfigError, match=r"^plan_relaxation: "):
            config_from_dict({"plan_relaxation": bad})


@pytest.mark.slow
def test_cascade_without_m_b_lands_with_plan_relaxation():
    """configs/paper.yaml (m_b off): the paper's cascade hovers in a plan-swap limit cycle
    (d ≈ 0.3 m, h ≈ 3.96 m) and does not land in 40 s; relaxed plans (α = 0.5) land."""
    from dmpc_codegen.sim.simulator import simulate

    config = load_config("configs/paper.yaml").with_overrides({"duration_s": 20.0})
    paper = simulate(config, "cascade").summary
    assert not paper["landed"] and paper["min_safety_margin_m"] > 1.5  # hovering, not landing
    relaxed = simulate(config.with_overrides({"plan_relaxation": 0.5}), "cascade").summary
    assert relaxed["landed"] and relaxed["safety_violation_steps"] == 0, relaxed
    assert relaxed["landing_time_s"] < 12.0
