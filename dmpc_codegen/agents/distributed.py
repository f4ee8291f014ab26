"""Algorithm 2: each vehicle solves (3) against the other's latest plan, the UAV also (2)."""

from __future__ import annotations

import numpy as np

from ..config import Config
from ..models import attitude_commands
from ..safety import distances_to_plan_with, landing_allowed
from .base import SolverFactory, StepOutput, UAVMeasurement
from ..measurement import usv_state
from .commands import horizontal_distances, plan_points
from .deck import DECK_THETA, OwnDeck, ReceivedDeck
from .disturbance import OwnDisturbance, may_descend
from .messages import TrajectoryMessage
from .planner import Planner
from .relaxation import RelaxedOtherPlan


def desired_velocity(config: Config) -> np.ndarray:
    v_des = config.usv.desired_velocity
    return np.zeros(2) if v_des is None else np.array(v_des, dtype=float)


def vertical_theta(config: Config, x_v: np.ndarray, x_h: np.ndarray, x_b: np.ndarray,
                   descend: bool = True) -> dict:
    """θ of problem (2): d̄ and b̄ from the UAV plan x̄_h and the USV prediction x̂_b
    (``descend``: see :func:`~.disturbance.may_descend`; False plans with d̄ ≥ d_s)."""
    d = distances_to_plan_with(horizontal_distances(x_h, x_b), descend, config.safety)
    return {"x0": x_v, "d": d, "b": landing_allowed(d, config.safety)}


class DistributedUAV:
    @classmethod
    def required_solvers(cls, config: Config) -> list[tuple[str, int]]:
        """The (problem, N) solvers this agent builds (what `generate --algorithm` makes)."""
        return [("distributed_uav", config.horizon), ("vertical", config.horizon)]

    def __init__(self, config: Config, solvers: SolverFactory):
        self.config = config
        self.N = config.horizon
        self.horizontal = Planner(solvers("distributed_uav", self.N))
        self.vertical = Planner(solvers("vertical", self.N))
        self.usv_plan = RelaxedOtherPlan(config.initial.x_b(), config.plan_relaxation)
        self.disturbance = OwnDisturbance(config, ("h", "v"))
        self.deck = ReceivedDeck(config)

    def step(self, step: int, measured: UAVMeasurement, inbox: list) -> StepOutput:
        self.usv_plan.update(inbox)
        self.deck.receive(inbox)
        self.disturbance.update({"h": measured.x_h,
                                 "v": self.deck.own_vertical(step, measured.x_v)})
        x_b = self.usv_plan.predict(step, self.N + 1)
        plan = self.horizontal.solve(step, x0=measured.x_h, x_other=x_b,
                                     **self.disturbance.theta("h"))
        theta_v = vertical_theta(self.config, measured.x_v, plan.x, x_b,
                                 may_descend(self.config, self.usv_plan.received > 0,
                                             self.disturbance))
        self.deck.update(step, measured.x_v[0], horizontal_distances(plan.x[:1], x_b[:1])[0])
        # The deck θ of (2) is the info's (the same start and length): computed once a step.
        deck = self.deck.info(step, self.N)
        vertical = self.vertical.solve(step, **theta_v, **self.disturbance.theta("v"),
                                       **deck.get(DECK_THETA, {}))
        a, w_cmd = plan.u[0], vertical.u[0, 0]
        attitude = attitude_commands(a, w_cmd, measured.x_v[1], self.config.uav.vertical)
        outbox = [TrajectoryMessage("uav", step, plan.x.copy())]
        return StepOutput(np.array([a[0], a[1], w_cmd]), outbox, attitude,
                          {"d": theta_v["d"], "b": theta_v["b"], "plan_start": step,
                           "plan_xyz": plan_points(plan.x, vertical.x),
                           **self.disturbance.info(), **deck},
                          self.horizontal.exhausted or self.vertical.exhausted)

    def applied(self, command: np.ndarray) -> None:
        """The command the vehicle applied over this step (for the disturbance estimate)."""
        self.disturbance.applied(command)

    def assume_other_state(self, state: np.ndarray) -> None:
        self.usv_plan.assume(state)

    def counters(self) -> dict:
        return {"qp_failures": self.horizontal.failures + self.vertical.failures,
                **self.deck.counters()}

    def close(self) -> None:
        pass


class DistributedUSV:
    @classmethod
    def required_solvers(cls, config: Config) -> list[tuple[str, int]]:
        return [("distributed_usv", config.horizon)]

    def __init__(self, config: Config, solvers: SolverFactory):
        self.N = config.horizon
        self.horizontal = Planner(solvers("distributed_usv", self.N))
        self.uav_plan = RelaxedOtherPlan(config.initial.x_h(), config.plan_relaxation)
        self.v_des = desired_velocity(config)
        self.disturbance = OwnDisturbance(config, ("b",))
        self.deck = OwnDeck(config, "distributed")

    def step(self, step: int, measured, inbox: list) -> StepOutput:
        self.uav_plan.update(inbox)
        x_b = usv_state(measured)
        self.disturbance.update({"b": x_b})
        x_h = self.uav_plan.predict(step, self.N + 1)
        plan = self.horizontal.solve(step, x0=x_b, x_other=x_h, v_des=self.v_des,
                                     **self.disturbance.theta("b"))
        message = TrajectoryMessage("usv", step, plan.x.copy(),
                                    deck=self.deck.update(step, measured))
        return StepOutput(plan.u[0].copy(), [message], info=self.disturbance.info(),
                          no_plan=self.horizontal.exhausted)

    def applied(self, command: np.ndarray) -> None:
        self.disturbance.applied(command)

    def assume_other_state(self, state: np.ndarray) -> None:
        self.uav_plan.assume(state)

    def counters(self) -> dict:
        return {"qp_failures": self.horizontal.failures}

    def close(self) -> None:
        pass
