"""One QP with its solver and the agent's previous plan to fall back on."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..backends.base import SolveResult, Solver
from .messages import shift_trajectory


@dataclass
class Plan:
    """An optimal (or fallback) solution: x (N+1 rows), u (N rows), first row at start_step."""

    x: np.ndarray
    u: np.ndarray
    start_step: int
    extra: dict

    def shifted_to(self, step: int) -> Plan:
        n = step - self.start_step
        return Plan(shift_trajectory(self.x, n), shift_trajectory(self.u, n), step,
                    {k: shift_trajectory(v, n) for k, v in self.extra.items()})


class Planner:
    """Solves one ParametricQP; on a failed solve returns the previous plan, shifted.

    A failed QP never becomes a command: the fallback is the last good plan moved to the
    current step (the paper's shift), and ``failures`` counts how often it was used.
    ``exhausted`` says that the last solve failed with no plan left: there was no good plan
    yet, or the last one (N inputs) started N or more steps ago, so its shift only repeats
    its final input.
    """

    def __init__(self, solver: Solver, state_key: str = "x", input_key: str = "u"):
        self.solver = solver
        self.qp = solver.qp
        self.state_key, self.input_key = state_key, input_key
        self.previous: Plan | None = None
        self.failures = 0
        self.last_result: SolveResult | None = None
        self.last_step: int | None = None
        self.good_step: int | None = None
        """Start step of the last good plan."""
        self.exhausted = False

    def solve(self, step: int, **theta) -> Plan:
        # The warm start moves along the horizon by the steps elapsed (a no-op where off).
        if self.last_step is not None and step > self.last_step:
            self.solver.shift_warm_start(step - self.last_step)
        self.last_step = step
        result = self.solver.solve(self.qp.pack_theta(**theta))
        self.last_result = result
        if result.ok:
            parts = self.qp.unpack(result.z)
            x, u = parts.pop(self.state_key), parts.pop(self.input_key)
            self.previous = Plan(x, u, step, parts)
            self.good_step, self.exhausted = step, False
            return self.previous
        self.failures += 1
        self.exhausted = self.good_step is None or step - self.good_step >= self.qp.horizon
        if self.previous is None:
            self.previous = self._hold(step, theta)
        return self.previous.shifted_to(step)

    def _hold(self, step: int, theta: dict) -> Plan:
        """No plan yet: every vehicle stays at its measured state (x0…) with zero input."""
        parts = self.qp.unpack(np.zeros(self.qp.n))
        for key in parts:
            if key.startswith("x"):
                x0 = theta.get("x0" + key[1:], theta.get("x0"))
                parts[key] = np.tile(np.ravel(x0), (self.qp.horizon + 1, 1))
        x, u = parts.pop(self.state_key), parts.pop(self.input_key)
        return Plan(x, u, step, parts)
