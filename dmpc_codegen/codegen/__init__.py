"""Embedded C solvers for the ParametricQPs: OSQP code generation + CasADi-generated data maps.

See :mod:`dmpc_codegen.codegen.pipeline` for the stages.  ``dmpc-codegen generate`` is the
command line; :class:`dmpc_codegen.backends.compiled.CompiledSolver` loads the result.
"""

from .folder import default_out_dir, folder_name, symbol_prefix
from .multi import multi_solver_test
from .pipeline import SolverBuild, generate_solver, generate_solvers, wanted_manifest

__all__ = ["SolverBuild", "default_out_dir", "folder_name", "generate_solver",
           "generate_solvers", "multi_solver_test", "symbol_prefix", "wanted_manifest"]
