"""Per step, the CPU time of each side's QP solves: a step's cost with the core to itself.

On a shared machine a step's wall time includes the turns the scheduler gives other
processes; the solving thread's CPU time (``time.thread_time``) does not. :class:`SolveClock`
wraps a solver factory and adds each solve's CPU time to its side's account, which the
benchmark takes after every step (``bench step``'s solve-CPU columns, ``bench horizon
--clock cpu``). The cascade's outer problems (their own thread, their own criterion) are
not on a step's account.
"""

from __future__ import annotations

import threading
import time

from ..agents import required_solvers
from ..config import Config
from ..roles import ROLES

SIDES = ("uav", "usv")


class SolveClock:
    """A solver factory whose solvers add their solving thread's CPU time to their side's
    account: what a step's solves cost without the turns a shared machine gives others.
    The cascade's outer problems (their own thread, reported apart) are not counted."""

    def __init__(self, factory, config: Config, algorithm: str):
        self.factory = factory
        cascade = algorithm == "cascade"
        self.side = {name: role.value for role in ROLES
                     for name, _ in required_solvers(algorithm, config, roles=(role,))
                     if not cascade or name.startswith("inner_")}
        self.lock = threading.Lock()
        self.cpu = dict.fromkeys(SIDES, 0.0)

    def __call__(self, name: str, horizon: int):
        solver = self.factory(name, horizon)
        side = self.side.get(name)
        if side is None:
            return solver
        solve = solver.solve

        def timed(theta):
            began = time.thread_time()
            try:
                return solve(theta)
            finally:
                with self.lock:
                    self.cpu[side] += time.thread_time() - began

        solver.solve = timed
        return solver

    def take(self) -> dict[str, float]:
        """Each side's CPU milliseconds since the last take."""
        with self.lock:
            taken = {side: 1e3 * seconds for side, seconds in self.cpu.items()}
            self.cpu = dict.fromkeys(SIDES, 0.0)
        return taken
