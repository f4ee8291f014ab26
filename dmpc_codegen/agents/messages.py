"""What the agents exchange, independent of how it travels (simulated link or network)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..estimation.deck import DeckForecast


@dataclass(frozen=True)
class TrajectoryMessage:
    """A predicted state trajectory x̄ (Algorithms 2 and 3); row 0 is the state at start_step.

    ``start_step`` is what the receiver shifts the plan by; ``sent_step`` is the step the
    message was sent at, what its age is measured from (the cascade resends a reference that
    started earlier; default: ``start_step``, as the distributed agents send a fresh plan).
    ``deck``: the USV's forecast of its pad (``landing.deck: predicted``; None otherwise).
    """

    sender: str
    start_step: int
    trajectory: np.ndarray
    sent_step: int | None = None
    deck: DeckForecast | None = None

    def __post_init__(self):
        if self.sent_step is None:
            object.__setattr__(self, "sent_step", self.start_step)


@dataclass(frozen=True)
class StateMessage:
    """Algorithm 1, USV ──► UAV: the USV's measured state x_b at ``step`` (and, with
    ``landing.deck: predicted``, its forecast of the pad)."""

    sender: str
    step: int
    state: np.ndarray
    deck: DeckForecast | None = None


@dataclass(frozen=True)
class InputMessage:
    """Algorithm 1, UAV ──► USV: u_b*[0] computed at ``step``."""

    sender: str
    step: int
    input: np.ndarray


Message = TrajectoryMessage | StateMessage | InputMessage


def message_step(message: Message) -> int:
    """The step a message was sent at (a trajectory's ``sent_step``, a state's or input's
    ``step``): the stale-plan guard measures the age of the newest contact from it."""
    return message.sent_step if isinstance(message, TrajectoryMessage) else message.step


def shift_trajectory(x: np.ndarray, n: int, length: int | None = None) -> np.ndarray:
    """The paper's n-step shift: x_new[k] = x_old[k+n] for k ≤ N−n, x_old[N] after.

    ``length`` rows are returned (default: as many as ``x`` has), padding with the last row.
    """
    if n < 0:
        raise ValueError(f"shift must be non-negative, got {n}")
    length = len(x) if length is None else length
    return x[np.minimum(np.arange(length) + n, len(x) - 1)]


class OtherPlan:
    """The most recent predicted trajectory x̂_other of the other vehicle.

    Until a plan arrives, the other vehicle is assumed to hold its initial state (the
    config's ``initial.*``, or the state its agent reported at the start: :meth:`assume`).
    """

    def __init__(self, initial_state: np.ndarray):
        self.trajectory = np.asarray(initial_state, dtype=float)[None, :]
        self.start_step = 0
        self.received = 0

    def assume(self, state: np.ndarray) -> None:
        """Hold the other vehicle at ``state`` until its first plan (only before one came)."""
        if self.received:
            raise ValueError("the other vehicle's start state after its first plan")
        state = np.asarray(state, dtype=float).ravel()
        if state.shape != self.trajectory.shape[1:]:
            raise ValueError(f"start state of shape {state.shape}, expected "
                             f"{self.trajectory.shape[1:]}")
        self.trajectory = state[None, :]

    def update(self, inbox: list) -> None:
        for message in inbox:
            if isinstance(message, TrajectoryMessage) and message.start_step >= self.start_step:
                self.trajectory = message.trajectory
                self.start_step = message.start_step
                self.received += 1

    def predict(self, step: int, length: int) -> np.ndarray:
        """x̂_other[0..length−1] starting at ``step``, shifted by the iterations elapsed."""
        return shift_trajectory(self.trajectory, max(step - self.start_step, 0), length)
