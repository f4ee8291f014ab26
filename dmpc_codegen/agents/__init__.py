"""UAV and USV agents for Algorithms 1–3: pure step functions with no I/O."""

from __future__ import annotations

from ..config import Config
from ..errors import ConfigError
from ..problems import PROBLEM_NAMES
from ..roles import ROLES, Role
from .base import Agent, SolverFactory, StepOutput, UAVMeasurement
from .cascade import CascadeUAV, CascadeUSV
from .centralized import CentralizedUAV, CentralizedUSV
from .distributed import DistributedUAV, DistributedUSV

AGENTS = {"centralized": {Role.UAV: CentralizedUAV, Role.USV: CentralizedUSV},
          "distributed": {Role.UAV: DistributedUAV, Role.USV: DistributedUSV},
          "cascade": {Role.UAV: CascadeUAV, Role.USV: CascadeUSV}}
"""algorithm ──► {role: its agent class}; each class declares ``required_solvers``."""


def agent_class(role: Role | str, algorithm: str) -> type:
    if algorithm not in AGENTS:
        raise ConfigError(f"algorithm: must be one of {', '.join(AGENTS)}, got {algorithm!r}")
    if role not in ROLES:
        raise ConfigError(f"role: must be one of {', '.join(ROLES)}, got {role!r}")
    return AGENTS[algorithm][Role(role)]


def required_solvers(algorithm: str, config: Config,
                     roles: tuple[Role, ...] = ROLES) -> list[tuple[str, int]]:
    """The (problem, N) solvers the agents of ``algorithm`` build, in the order of
    PROBLEM_NAMES, without repeats: the one declaration `generate --algorithm` and `check`
    use (each class's ``required_solvers``)."""
    classes = [agent_class(role, algorithm) for role in roles]
    pairs = {pair for cls in classes for pair in cls.required_solvers(config)}
    return sorted(pairs, key=lambda pair: (PROBLEM_NAMES.index(pair[0]), pair[1]))


def make_agent(role: Role | str, config: Config, solvers: SolverFactory, algorithm: str | None = None,
               realtime: bool = False) -> Agent:
    """The agent of ``role`` ('uav' or 'usv'); only its own solvers are built."""
    algorithm = algorithm or config.algorithm
    cls = agent_class(role, algorithm)
    if algorithm == "cascade":
        return cls(config, solvers, realtime)
    return cls(config) if cls is CentralizedUSV else cls(config, solvers)


def make_agents(config: Config, solvers: SolverFactory, algorithm: str | None = None,
                realtime: bool = False) -> tuple[Agent, Agent]:
    """(UAV agent, USV agent) of ``algorithm`` (default: the config's)."""
    uav, usv = (make_agent(role, config, solvers, algorithm, realtime) for role in ROLES)
    return uav, usv


__all__ = ["AGENTS", "ROLES", "Agent", "StepOutput", "UAVMeasurement", "SolverFactory",
           "agent_class", "make_agent", "make_agents", "required_solvers"]
