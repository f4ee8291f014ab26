"""Algorithm 1: the UAV solves (1) and (2) for both vehicles; the USV applies what it gets.

Messages take one step (sent at k, used at k + 1), so the UAV compensates as Algorithm 2
does with its one-step shift: it predicts the USV's state from the last one received with
the inputs it has sent since (assuming they were applied), and sends the plan's input for
the step at which the USV will apply it, u_b*[1]. When messages stop, the UAV keeps
predicting from its last USV state with its own commands, which the USV no longer gets:
"the UAV will continue moving, expecting the USV to move along with it" (Sect. 4).
"""

from __future__ import annotations

import numpy as np

from ..config import Config
from ..models import attitude_commands, usv
from ..safety import distances_to_plan_with, landing_allowed
from .base import SolverFactory, StepOutput, UAVMeasurement
from ..measurement import usv_state
from .commands import horizontal_distances
from .deck import DECK_THETA, OwnDeck, ReceivedDeck
from .distributed import desired_velocity
from .disturbance import OwnDisturbance, RemoteDisturbance, may_descend
from .messages import InputMessage, StateMessage
from .planner import Planner


class CentralizedUAV:
    @classmethod
    def required_solvers(cls, config: Config) -> list[tuple[str, int]]:
        """The (problem, N) solvers this agent builds (what `generate --algorithm` makes)."""
        return [("centralized", config.horizon), ("vertical", config.horizon)]

    def __init__(self, config: Config, solvers: SolverFactory):
        self.config = config
        N = config.horizon
        self.horizontal = Planner(solvers("centralized", N), "x_h", "u_h")
        self.vertical = Planner(solvers("vertical", N))
        self.usv_model = usv(config)
        self.usv_state, self.usv_state_step = config.initial.x_b(), 0
        self.usv_heard = False
        """A state the USV sent has arrived (else x̂_b is the assumed start state)."""
        self.inputs_sent: dict[int, np.ndarray] = {}
        """u_b sent for each step at which the USV applies it."""
        self.v_des = desired_velocity(config)
        self.disturbance = OwnDisturbance(config, ("h", "v"))
        self.usv_disturbance = RemoteDisturbance(config)
        self.deck = ReceivedDeck(config)

    def _horizontal_disturbance(self) -> dict:
        """θ ``disturbance`` of (1): the UAV's d̂_h and the USV's d̂_b from its states."""
        theta = self.disturbance.theta("h")
        if theta:
            theta["disturbance"] = np.concatenate([theta["disturbance"],
                                                   self.usv_disturbance.value])
        return theta

    def predicted_usv_state(self, step: int) -> np.ndarray:
        """x̂_b[step]: the last received state moved on with the inputs sent since (and the
        estimated disturbance, when on)."""
        x = self.usv_state
        push = self.usv_disturbance.push() if self.usv_disturbance.on else None
        for i in range(self.usv_state_step, step):
            x = self.usv_model.step(x, self.inputs_sent.get(i, np.zeros(2)))
            if push is not None:
                x = x + push
        return x

    def step(self, step: int, measured: UAVMeasurement, inbox: list) -> StepOutput:
        # With no new USV state the UAV keeps (and predicts from) its last one.
        states = [m for m in inbox if isinstance(m, StateMessage)]
        if states:
            newest = max(states, key=lambda m: m.step)
            if newest.step >= self.usv_state_step:
                self.usv_disturbance.received(newest.step, newest.state, self.inputs_sent)
                self.usv_state, self.usv_state_step = newest.state, newest.step
                self.usv_heard = True
                self.inputs_sent = {k: u for k, u in self.inputs_sent.items() if k >= newest.step}
        self.deck.receive(inbox)
        self.disturbance.update({"h": measured.x_h,
                                 "v": self.deck.own_vertical(step, measured.x_v)})
        plan = self.horizontal.solve(step, x0_h=measured.x_h,
                                     x0_b=self.predicted_usv_state(step), v_des=self.v_des,
                                     **self._horizontal_disturbance())
        d = distances_to_plan_with(horizontal_distances(plan.x, plan.extra["x_b"]),
                                   may_descend(self.config, self.usv_heard, self.disturbance),
                                   self.config.safety)
        b = landing_allowed(d, self.config.safety)
        self.deck.update(step, measured.x_v[0],
                         horizontal_distances(plan.x[:1], plan.extra["x_b"][:1])[0])
        deck = self.deck.info(step, self.config.horizon)
        vertical = self.vertical.solve(step, x0=measured.x_v, d=d, b=b,
                                       **self.disturbance.theta("v"), **deck.get(DECK_THETA, {}))
        a, w_cmd = plan.u[0], vertical.u[0, 0]
        attitude = attitude_commands(a, w_cmd, measured.x_v[1], self.config.uav.vertical)
        u_b = plan.extra["u_b"][1]
        self.inputs_sent[step + 1] = u_b
        return StepOutput(np.array([a[0], a[1], w_cmd]), [InputMessage("uav", step + 1, u_b)],
                          attitude, {"d": d, "b": b, **self.disturbance.info(),
                           **self.usv_disturbance.info(), **deck},
                          self.horizontal.exhausted or self.vertical.exhausted)

    def applied(self, command: np.ndarray) -> None:
        """The command the vehicle applied over this step (for the disturbance estimate)."""
        self.disturbance.applied(command)

    def assume_other_state(self, state: np.ndarray) -> None:
        """x_b at step 0 until the USV's first state message."""
        if self.usv_state_step or self.inputs_sent:
            raise ValueError("the USV's start state after the start")
        self.usv_state = np.asarray(state, dtype=float).ravel().copy()

    def counters(self) -> dict:
        return {"qp_failures": self.horizontal.failures + self.vertical.failures,
                **self.deck.counters()}

    def close(self) -> None:
        pass


class CentralizedUSV:
    """Sends its measured state (and its deck forecast) each step; applies the newest input,
    or none at all."""

    @classmethod
    def required_solvers(cls, config: Config) -> list[tuple[str, int]]:
        return []

    def __init__(self, config: Config):
        self.deck = OwnDeck(config, "centralized")

    def step(self, step: int, measured, inbox: list) -> StepOutput:
        inputs = [m for m in inbox if isinstance(m, InputMessage) and m.step <= step]
        command = max(inputs, key=lambda m: m.step).input if inputs else np.zeros(2)
        state = np.array(usv_state(measured), dtype=float)
        return StepOutput(np.array(command, dtype=float),
                          [StateMessage("usv", step, state, self.deck.update(step, measured))])

    def assume_other_state(self, state: np.ndarray) -> None:
        """Nothing to assume: the USV applies the UAV's inputs and sends its own state."""

    def applied(self, command: np.ndarray) -> None:
        """Nothing to estimate: the UAV plans the USV's inputs."""

    def counters(self) -> dict:
        return {"qp_failures": 0}

    def close(self) -> None:
        pass
