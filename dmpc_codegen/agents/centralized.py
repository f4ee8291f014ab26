"""Algorithm 1: the UAV solves (1) and (2) for both vehicles; the USV applies what it gets."""

from __future__ import annotations

import numpy as np

from ..config import Config
from ..safety import landing_allowed
from .base import SolverFactory, StepOutput, UAVMeasurement
from .commands import attitude_commands, horizontal_distances
from .messages import InputMessage, StateMessage
from .planner import Planner


class CentralizedUAV:
    def __init__(self, config: Config, solvers: SolverFactory):
        self.config = config
        N = config.horizon
        self.horizontal = Planner(solvers("centralized", N), "x_h", "u_h")
        self.vertical = Planner(solvers("vertical", N))
        init = config.initial.usv
        self.usv_state = np.array(init.position + init.velocity, dtype=float)
        v_des = config.usv.desired_velocity
        self.v_des = np.zeros(2) if v_des is None else np.array(v_des, dtype=float)

    def step(self, step: int, measured: UAVMeasurement, inbox: list) -> StepOutput:
        # With no new USV state the UAV keeps its last one (line 2 of Algorithm 1).
        states = [m for m in inbox if isinstance(m, StateMessage)]
        if states:
            self.usv_state = max(states, key=lambda m: m.step).state
        plan = self.horizontal.solve(step, x0_h=measured.x_h, x0_b=self.usv_state,
                                     v_des=self.v_des)
        d = horizontal_distances(plan.x, plan.extra["x_b"])
        vertical = self.vertical.solve(step, x0=measured.x_v, d=d,
                                       b=landing_allowed(d, self.config.safety))
        a, w_cmd = plan.u[0], vertical.u[0, 0]
        command = np.array([a[0], a[1], w_cmd])
        attitude = attitude_commands(a, w_cmd, measured.x_v[1], self.config.uav.vertical)
        outbox = [InputMessage("uav", step, plan.extra["u_b"][0].copy())]
        return StepOutput(command, outbox, attitude, {"d": d, "b": landing_allowed(d, self.config.safety)})

    def counters(self) -> dict:
        return {"qp_failures": self.horizontal.failures + self.vertical.failures}

    def close(self) -> None:
        pass


class CentralizedUSV:
    """Sends its measured state each step; applies the newest input, or none at all."""

    def step(self, step: int, measured: np.ndarray, inbox: list) -> StepOutput:
        inputs = [m for m in inbox if isinstance(m, InputMessage)]
        command = max(inputs, key=lambda m: m.step).input if inputs else np.zeros(2)
        return StepOutput(np.array(command, dtype=float),
                          [StateMessage("usv", step, np.array(measured, dtype=float))])

    def counters(self) -> dict:
        return {"qp_failures": 0}

    def close(self) -> None:
        pass
