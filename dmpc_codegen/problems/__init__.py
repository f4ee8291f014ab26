"""Problems (1)–(4) of the paper as parametric sparse QPs, by name."""

from __future__ import annotations

from ..config import Config
from ..errors import ProblemError
from ..qp import ParametricQP, StageSpec, build_parametric_qp
from .disturbance import with_disturbance
from .formulations import gate_by_bounds, relax_initial_rows
from .horizontal import centralized, distributed
from .inner import inner
from .vertical import vertical

_SPECS = {
    "centralized": centralized,
    "distributed_uav": lambda config: distributed(config, "uav"),
    "distributed_usv": lambda config: distributed(config, "usv"),
    "vertical": vertical,
    "inner_h": lambda config: inner(config, "h"),
    "inner_b": lambda config: inner(config, "b"),
    "inner_v": lambda config: inner(config, "v"),
}

PROBLEM_NAMES = tuple(_SPECS)
"""Every problem: (1) centralized, (3) distributed_uav / distributed_usv, (2) vertical and
(4) inner_h / inner_b / inner_v."""

INNER_PROBLEMS = ("inner_h", "inner_b", "inner_v")


def stage_spec(name: str, config: Config) -> StageSpec:
    if name not in _SPECS:
        raise ProblemError(f"problem: unknown name {name!r}; valid names are: "
                           f"{', '.join(PROBLEM_NAMES)}")
    spec = _SPECS[name](config)
    return with_disturbance(spec, config) if config.estimation.disturbance == "on" else spec


def build_problem(name: str, config: Config, horizon: int) -> ParametricQP:
    """The ParametricQP of problem ``name`` at horizon N = ``horizon``, reformulated as its
    ``solver.problems.<name>`` entry asks (problems/formulations.py; none by default)."""
    spec = stage_spec(name, config)
    chosen = config.solver.problems.overrides(name)
    if chosen.get("height_gate") == "bounds":
        spec = gate_by_bounds(spec, config.cost.height_weight)
    if chosen.get("relax_initial_rows"):
        spec = relax_initial_rows(spec)
    return build_parametric_qp(spec, horizon)


def default_horizon(name: str, config: Config) -> int:
    """The configured horizon of a problem: N_in for the inner problems, N otherwise."""
    return config.inner_horizon if name in INNER_PROBLEMS else config.horizon
