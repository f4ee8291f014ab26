"""A short run and a solver forced to fail: the deployed pair and ``simulate`` are put into the
same hold (a failed solve with no plan left) on the same problem."""

from dmpc_codegen.backends.base import failed_result
from dmpc_codegen.config import config_from_dict

N = 10
CONFIG = config_from_dict({"horizon": N, "outer_horizon": N, "inner_horizon": 5,
                           "duration_s": 2.0})


class FailingAfter:
    """A Solver that solves ``good`` times, then reports FAILED for ever (a forced failure)."""

    def __init__(self, solver, good: int):
        self.solver, self.qp, self.good = solver, solver.qp, good
        self.calls = 0

    def solve(self, theta):
        self.calls += 1
        if self.calls > self.good:
            return failed_result("forced failure (test)", 0.0)
        return self.solver.solve(theta)

    def shift_warm_start(self, n: int) -> None:
        self.solver.shift_warm_start(n)
