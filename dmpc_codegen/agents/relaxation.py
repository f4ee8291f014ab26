"""Relaxation of the exchanged plan: x̂ ← α·x̂_new + (1 − α)·x̂_prev (config ``plan_relaxation``).

With α = 1 (the default) this is the paper's Algorithms 2–3: each received plan replaces the
previous one. In the cascade without the USV's secondary objective m_b (``configs/paper.yaml``)
the two vehicles then chase each other's last plan: every c steps each replans towards where
the other planned to be, the plans swap sides, and the predicted distances d̄ keep crossing
d_s, so the vertical problem never lets the UAV descend (a limit cycle of ≈ 4c steps; no
landing in 40 s). Averaging each new plan with the previous prediction, moved to the new
plan's start step, damps that exchange like an under-relaxed Jacobi iteration, at the price
of reacting more slowly to genuine changes of the other vehicle's plan.
"""

from __future__ import annotations

import numpy as np

from .messages import OtherPlan, TrajectoryMessage, shift_trajectory


class RelaxedOtherPlan:
    """:class:`OtherPlan` whose received trajectories are relaxed with factor α ∈ (0, 1].

    The first plan received replaces the initial-state assumption as it is (there is no
    exchanged plan to relax against yet); later ones are blended with the prediction they
    replace. ``predict`` and the attributes are those of the wrapped OtherPlan.
    """

    def __init__(self, initial_state: np.ndarray, alpha: float = 1.0):
        if not 0.0 < alpha <= 1.0:
            raise ValueError(f"plan_relaxation: must be in (0, 1], got {alpha}")
        self.plan = OtherPlan(initial_state)
        self.alpha = alpha

    def update(self, inbox: list) -> None:
        for message in inbox:
            previous = (self.plan.trajectory, self.plan.start_step, self.plan.received)
            self.plan.update([message])
            if self.alpha < 1.0 and previous[2] > 0 and self.plan.received > previous[2]:
                self.plan.trajectory = self._blend(message, *previous[:2])

    def _blend(self, message: TrajectoryMessage, trajectory: np.ndarray, start: int):
        new = np.asarray(message.trajectory, dtype=float)
        before = shift_trajectory(trajectory, message.start_step - start, len(new))
        return self.alpha * new + (1.0 - self.alpha) * before

    def assume(self, state: np.ndarray) -> None:
        self.plan.assume(state)

    def predict(self, step: int, length: int) -> np.ndarray:
        return self.plan.predict(step, length)

    @property
    def start_step(self) -> int:
        return self.plan.start_step

    @property
    def received(self) -> int:
        return self.plan.received
