"""Agent pieces: the shift formula, the link, commands, and the failed-QP fallback."""

import numpy as np
import pytest

from dmpc_codegen.agents import UAVMeasurement
from dmpc_codegen.agents.commands import GRAVITY, attitude_commands
from dmpc_codegen.agents.distributed import DistributedUAV
from dmpc_codegen.agents.messages import OtherPlan, TrajectoryMessage, shift_trajectory
from dmpc_codegen.backends import SolveResult, SolveStatus, solver_factory
from dmpc_codegen.config import CommsParams, Dropout, VerticalParams, load_config
from dmpc_codegen.sim.channel import Link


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
    comms = CommsParams(dropouts=[Dropout(1.0, 0.5)], loss_probability=0.0, delay_steps=2)
    link = Link(comms, 0.05, np.random.default_rng(0))
    link.send("a", 0)
    assert link.receive(2) == [] and link.receive(3) == ["a"]
    assert not link.send("b", 20) and not link.send("c", 29) and link.send("d", 30)
    assert (link.counters.sent, link.counters.lost) == (4, 2)
    lossy = Link(CommsParams(loss_probability=0.3), 0.05, np.random.default_rng(5))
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


def test_failed_qp_falls_back_to_shifted_plan():
    config = load_config("configs/scenarios/nominal.yaml")
    config.horizon = 20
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

    config = load_config("configs/scenarios/nominal.yaml")
    config.outer_horizon, config.inner_horizon, config.outer_period = 30, 10, 5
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
