"""A solver factory for the horizon sweep on the ``compiled`` backend: generate, then load.

A sweep visits horizons nobody generated beforehand, so each (problem, N) is generated and
compiled on first use into ``solver_dir`` (skipped when its manifest is current), then
loaded by the compiled backend exactly as ``solver_factory('compiled', ...)`` would.
"""

from __future__ import annotations

from pathlib import Path

from ..config import Config


def generating_factory(config: Config, solver_dir=None):
    # The compiled backend needs the codegen stack (templates, CMake): loaded when used.
    from ..backends import problem_solver, solver_factory
    from ..codegen.pipeline import generate_solver
    from ..problems import build_problem

    out_dir = Path(solver_dir or "generated")

    def make(name: str, horizon: int):
        chosen = config.solver.backend_for(name)
        if chosen not in (None, "compiled"):  # solver.problems.<name>.backend: not generated
            return solver_factory(chosen, config)(name, horizon)
        qp = build_problem(name, config, horizon)
        generate_solver(qp, config.solver.for_problem(name), out_dir)
        return problem_solver("compiled", qp, config, generated_dir=out_dir)

    return make
