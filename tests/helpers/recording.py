"""Solvers that keep every θ they were asked to solve (what an agent fed its problems)."""

from dmpc_codegen.backends import solver_factory


class Recording:
    """Wraps a solver and keeps every θ it was asked to solve."""

    def __init__(self, solver):
        self.solver, self.qp, self.thetas = solver, solver.qp, []

    def solve(self, theta):
        self.thetas.append(self.qp.theta_layout.unpack(theta.copy()))
        return self.solver.solve(theta)

    def shift_warm_start(self, steps):
        self.solver.shift_warm_start(steps)


def recording_solvers(config):
    """A solver factory whose solvers record their θ, and the dict of them by problem."""
    base = solver_factory("python", config)
    recorders = {}

    def make(name, n):
        recorders[name] = Recording(base(name, n))
        return recorders[name]
    return make, recorders
