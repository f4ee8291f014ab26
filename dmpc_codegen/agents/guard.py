"""The UAV's stale-plan guard: when the USV's last plan has run out, do not descend.

The agents shift the last received USV plan (the paper's n-step shift), which pads it with
its final row: past its end the boat is predicted to stand still at its last planned
position. A dead or silent USV then becomes a phantom the UAV would happily land on. Once
the newest USV message is ``after_steps`` old, the guard replaces the vertical command by
the solution of problem (2) with d̄ ≥ d_s everywhere (hence b̄ = 0 and h ≥ h_s at every
step): the UAV climbs to, or holds above, the safe height h_s until the USV is heard again.
The horizontal command is kept (the UAV follows the last known plan of the boat).

Default: ``safety.stale_guard_s`` when the config sets it, otherwise (deployment) the plan
length N or 1 s, whichever is shorter. The simulator uses the guard only when the config
sets ``safety.stale_guard_s`` (the paper's algorithms have none). Waiting for the whole plan is not
enough at long horizons: a boat whose computer died coasts (zero input), and by the end of
a 5 s plan (N = 100) it is ~3 m behind it, while the UAV descends towards the plan (measured:
USV killed 3 s into the landing, 119 violation steps with N, none with 1 s). The price is
that a UAV whose link breaks for longer than 1 s climbs instead of continuing to land on the
old plan, as the paper's distributed algorithm does; ``after_steps`` sets the trade-off.
"""

from __future__ import annotations

import numpy as np

from ..config import Config, guard_message, minimum_guard_steps
from ..errors import ConfigError, OptionError
from ..models import attitude_commands
from .base import StepOutput, UAVMeasurement
from .deck import DECK_THETA
from .planner import Planner

GUARD_AFTER_S = 1.0
"""Default silence (s) after which the guard holds the UAV at the safe height."""


def guard_after_steps(config: Config, algorithm: str, after_steps: int | None = None,
                      source: str = "after_steps") -> int:
    """The guard's silence threshold (steps): ``after_steps``, else ``safety.stale_guard_s``,
    else N or 1 s, whichever is shorter. Too short a one raises naming its origin
    (:class:`OptionError` ``source``, or :class:`ConfigError` for the config's); callers check
    it before they build any solver."""
    if after_steps is None:
        source = "safety.stale_guard_s"
    if after_steps is None and config.safety.stale_guard_s is not None:
        after_steps = int(round(config.safety.stale_guard_s / config.sample_time))
    if after_steps is None:
        after_steps = min(config.plan_horizon(algorithm),
                          int(round(GUARD_AFTER_S / config.sample_time)))
    # A shorter threshold would fire with a perfect link (the config checks its own
    # algorithm; a caller may choose another algorithm or another threshold).
    if int(after_steps) < minimum_guard_steps(config, algorithm):
        reason = guard_message(config, algorithm, int(after_steps))
        if source == "safety.stale_guard_s":
            raise ConfigError(f"{source}: {reason}")
        raise OptionError(source, reason)
    return int(after_steps)


class StaleGuard:
    """``after_steps`` overrides the config; ``source`` is the caller's name for it, which a
    too short value's :class:`OptionError` names."""

    def __init__(self, config: Config, solvers, algorithm: str, after_steps: int | None = None,
                 source: str = "after_steps"):
        self.config = config
        self.horizon = config.plan_horizon(algorithm)
        self.after_steps = guard_after_steps(config, algorithm, after_steps, source)
        self.vertical = Planner(solvers("vertical", self.horizon))
        far = config.safety.d_s + 1.0
        self.d = np.full(self.horizon + 1, far)
        self.b = np.zeros(self.horizon + 1)
        self.active_steps = 0

    def stale(self, step: int, last_contact_step: int) -> bool:
        return step - last_contact_step > self.after_steps

    def __call__(self, step: int, measured: UAVMeasurement, out: StepOutput,
                 last_contact_step: int) -> tuple[StepOutput, bool]:
        if not self.stale(step, last_contact_step):
            return out, False
        self.active_steps += 1
        # The agent's vertical disturbance estimate, when it keeps one (estimation.disturbance).
        disturbance = ({"disturbance": out.info["disturbance_v"]}
                       if "disturbance_v" in out.info else {})
        # And its deck θ over the plan horizon (landing.deck: predicted).
        deck = out.info.get(DECK_THETA, {})
        plan = self.vertical.solve(step, x0=measured.x_v, d=self.d, b=self.b, **disturbance,
                                   **deck)
        command = np.array(out.command, dtype=float)
        command[2] = plan.u[0, 0]
        attitude = attitude_commands(command[:2], command[2], measured.x_v[1],
                                     self.config.uav.vertical)
        no_plan = out.no_plan or self.vertical.exhausted  # the agent's may be the horizontal
        return StepOutput(command, out.outbox, attitude, {**out.info, "guard": True},
                          no_plan), True
