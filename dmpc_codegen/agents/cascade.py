"""Algorithm 3: outer problems (3) and (2) every c steps, inner tracking problems (4) each step."""

from __future__ import annotations

import numpy as np

from ..config import Config
from ..models import attitude_commands
from ..safety import distances_to_plan_with
from .base import SolverFactory, StepOutput, UAVMeasurement
from ..measurement import usv_state
from .commands import horizontal_distances, plan_points
from .deck import OwnDeck, ReceivedDeck
from .distributed import desired_velocity, vertical_theta
from .disturbance import OwnDisturbance, may_descend
from .messages import TrajectoryMessage, shift_trajectory
from .outer_loop import OuterLoop
from .planner import Plan, Planner
from .relaxation import RelaxedOtherPlan


def track(planner: Planner, step: int, x0: np.ndarray, reference: Plan, N_in: int,
          **theta) -> Plan:
    """Solve (4): follow the reference from the current step for N_in steps."""
    n = step - reference.start_step
    return planner.solve(step, x0=x0, x_ref=shift_trajectory(reference.x, n, N_in + 1),
                         u_ref=shift_trajectory(reference.u, n, N_in), **theta)


class CascadeUAV:
    @classmethod
    def required_solvers(cls, config: Config) -> list[tuple[str, int]]:
        """The (problem, N) solvers this agent builds (what `generate --algorithm` makes)."""
        N, N_in = config.plan_horizon("cascade"), config.inner_horizon
        return [("distributed_uav", N), ("vertical", N), ("inner_h", N_in), ("inner_v", N_in)]

    def __init__(self, config: Config, solvers: SolverFactory, realtime: bool = False):
        self.config = config
        self.c, self.N, self.N_in = config.outer_period, config.plan_horizon("cascade"), config.inner_horizon
        self.outer_h = Planner(solvers("distributed_uav", self.N))
        self.outer_v = Planner(solvers("vertical", self.N))
        self.inner_h = Planner(solvers("inner_h", self.N_in))
        self.inner_v = Planner(solvers("inner_v", self.N_in))
        self.usv_plan = RelaxedOtherPlan(config.initial.x_b(), config.plan_relaxation)
        self.outer = OuterLoop(self._solve_outer, self.c, config.sample_time, realtime)
        self.ref_h: Plan | None = None
        self.ref_v: Plan | None = None
        self.disturbance = OwnDisturbance(config, ("h", "v"))
        # A commit reaches the inner loop with the outer reference that carries it: submitted
        # at the next multiple of c, used c steps later. The USV's forecasts come every c steps.
        self.deck = ReceivedDeck(config, 2 * self.c, self.c)

    def _solve_outer(self, start: int, x_h0, x_v0, x_b, x_h_ref=None, descend=True,
                     d_h=None, d_v=None, deck=None):
        """(3) and (2) from the states at ``start``; d_h, d_v: the disturbance θ (or {});
        ``deck``: the deck θ of (2) from ``start`` (or {})."""
        plan_h = self.outer_h.solve(start, x0=x_h0, x_other=x_b, **(d_h or {}))
        # d̄ from the current reference (line 9), or from the new plan when there is none yet.
        theta_v = vertical_theta(self.config, x_v0, plan_h.x if x_h_ref is None else x_h_ref, x_b,
                                 descend)
        return plan_h, self.outer_v.solve(start, **theta_v, **(d_v or {}), **(deck or {}))

    def step(self, step: int, measured: UAVMeasurement, inbox: list) -> StepOutput:
        self.usv_plan.update(inbox)
        self.deck.receive(inbox)
        self.disturbance.update({"h": measured.x_h,
                                 "v": self.deck.own_vertical(step, measured.x_v)})
        d_h, d_v = self.disturbance.theta("h"), self.disturbance.theta("v")
        descend = may_descend(self.config, self.usv_plan.received > 0, self.disturbance)
        self.deck.update(step, measured.x_v[0], horizontal_distances(
            measured.x_h[None, :], self.usv_plan.predict(step, 1))[0])
        outbox, info = [], {}
        if step % self.c == 0:
            if self.ref_h is None:
                x_b = self.usv_plan.predict(step, self.N + 1)
                self.ref_h, self.ref_v = self._solve_outer(step, measured.x_h, measured.x_v, x_b,
                                                           None, descend, d_h, d_v,
                                                           self.deck.theta(step, self.N + 1))
            else:
                result = self.outer.collect(step)
                if result is not None:
                    self.ref_h, self.ref_v = result
            outbox.append(TrajectoryMessage("uav", self.ref_h.start_step, self.ref_h.x.copy(),
                                             sent_step=step))
            info = {"plan_start": self.ref_h.start_step,
                    "plan_xyz": plan_points(self.ref_h.x, self.ref_v.x)}
        inner_h = track(self.inner_h, step, measured.x_h, self.ref_h, self.N_in, **d_h)
        # d̄ of the inner vertical problem: the inner horizontal plan against the newest USV
        # plan, so the safety region holds even where the outer reference is out of date.
        d_in = distances_to_plan_with(
            horizontal_distances(inner_h.x, self.usv_plan.predict(step, self.N_in + 1)),
            descend, self.config.safety)
        inner_v = track(self.inner_v, step, measured.x_v, self.ref_v, self.N_in, d=d_in, **d_v,
                        **self.deck.theta(step, self.N_in + 1))
        if step % self.c == 0:
            start = step + self.c
            self.outer.submit(start, start, inner_h.x[self.c], inner_v.x[self.c],
                              self.usv_plan.predict(start, self.N + 1),
                              shift_trajectory(self.ref_h.x, start - self.ref_h.start_step,
                                               self.N + 1), descend, d_h, d_v,
                              self.deck.theta(start, self.N + 1))
        a, w_cmd = inner_h.u[0], inner_v.u[0, 0]
        attitude = attitude_commands(a, w_cmd, measured.x_v[1], self.config.uav.vertical)
        return StepOutput(np.array([a[0], a[1], w_cmd]), outbox, attitude,
                          info | self.disturbance.info() | self.deck.info(step, self.N),
                          self.inner_h.exhausted or self.inner_v.exhausted)

    def applied(self, command: np.ndarray) -> None:
        """The command the vehicle applied over this step (for the disturbance estimate)."""
        self.disturbance.applied(command)

    def assume_other_state(self, state: np.ndarray) -> None:
        self.usv_plan.assume(state)

    def counters(self) -> dict:
        planners = (self.outer_h, self.outer_v, self.inner_h, self.inner_v)
        return {"qp_failures": sum(p.failures for p in planners),
                "outer_budget_misses": self.outer.budget_misses,
                "outer_compute_s": list(self.outer.compute_s), **self.deck.counters()}

    def close(self) -> None:
        self.outer.close()


class CascadeUSV:
    @classmethod
    def required_solvers(cls, config: Config) -> list[tuple[str, int]]:
        N, N_in = config.plan_horizon("cascade"), config.inner_horizon
        return [("distributed_usv", N), ("inner_b", N_in)]

    def __init__(self, config: Config, solvers: SolverFactory, realtime: bool = False):
        self.c, self.N, self.N_in = config.outer_period, config.plan_horizon("cascade"), config.inner_horizon
        self.outer_b = Planner(solvers("distributed_usv", self.N))
        self.inner_b = Planner(solvers("inner_b", self.N_in))
        self.uav_plan = RelaxedOtherPlan(config.initial.x_h(), config.plan_relaxation)
        self.v_des = desired_velocity(config)
        self.outer = OuterLoop(self._solve_outer, self.c, config.sample_time, realtime)
        self.ref: Plan | None = None
        self.disturbance = OwnDisturbance(config, ("b",))
        self.deck = OwnDeck(config, "cascade")

    def _solve_outer(self, start: int, x0, x_h, d_b=None):
        return self.outer_b.solve(start, x0=x0, x_other=x_h, v_des=self.v_des, **(d_b or {}))

    def step(self, step: int, measured, inbox: list) -> StepOutput:
        self.uav_plan.update(inbox)
        deck = self.deck.update(step, measured)
        measured = usv_state(measured)
        self.disturbance.update({"b": measured})
        d_b = self.disturbance.theta("b")
        outbox = []
        if step % self.c == 0:
            if self.ref is None:
                self.ref = self._solve_outer(step, measured, self.uav_plan.predict(step, self.N + 1),
                                             d_b)
            else:
                self.ref = self.outer.collect(step) or self.ref
            outbox.append(TrajectoryMessage("usv", self.ref.start_step, self.ref.x.copy(),
                                             sent_step=step, deck=deck))
        inner = track(self.inner_b, step, measured, self.ref, self.N_in, **d_b)
        if step % self.c == 0:
            start = step + self.c
            self.outer.submit(start, start, inner.x[self.c], self.uav_plan.predict(start, self.N + 1),
                              d_b)
        return StepOutput(inner.u[0].copy(), outbox, info=self.disturbance.info(),
                          no_plan=self.inner_b.exhausted)

    def applied(self, command: np.ndarray) -> None:
        self.disturbance.applied(command)

    def assume_other_state(self, state: np.ndarray) -> None:
        self.uav_plan.assume(state)

    def counters(self) -> dict:
        return {"qp_failures": self.outer_b.failures + self.inner_b.failures,
                "outer_budget_misses": self.outer.budget_misses,
                "outer_compute_s": list(self.outer.compute_s)}

    def close(self) -> None:
        self.outer.close()
