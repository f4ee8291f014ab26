"""The agent interface: pure step functions, no I/O, no clock, no transport, no plant."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..backends.base import SolverFactory
from ..measurement import UAVMeasurement

__all__ = ["Agent", "SolverFactory", "StepOutput", "UAVMeasurement"]


@dataclass
class StepOutput:
    """What one agent iteration returns.

    ``command``: UAV [a_x, a_y, w_cmd] or USV [a_x, a_y]; ``attitude``: (φ_cmd, θ_cmd) for the
    UAV; ``outbox``: messages to send; ``info``: per-iteration diagnostics; ``no_plan``: a
    solve behind the command failed with no plan left (``Planner.exhausted``), so the
    command is no MPC command — a deployed agent holds its vehicle instead of applying it.
    """

    command: np.ndarray
    outbox: list
    attitude: tuple[float, float] | None = None
    info: dict = field(default_factory=dict)
    no_plan: bool = False


class Agent(Protocol):
    def step(self, step: int, measured, inbox: list) -> StepOutput: ...

    def assume_other_state(self, state: np.ndarray) -> None:
        """Before step 0: the other vehicle's start state as its agent reported it (UAV x_h,
        USV x_b), assumed until its first message instead of the config's ``initial.*``."""
        ...

    def applied(self, command: np.ndarray) -> None:
        """After the step: the command the vehicle really applied (the hold when it held,
        the guard's when it guarded), for the agent's own disturbance estimate."""
        ...

    def counters(self) -> dict: ...

    def close(self) -> None: ...
