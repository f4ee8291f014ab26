"""UAV and USV agents for Algorithms 1–3: pure step functions with no I/O."""

from __future__ import annotations

from ..config import Config
from ..errors import ConfigError
from .base import SolverFactory, StepOutput, UAVMeasurement
from .cascade import CascadeUAV, CascadeUSV
from .centralized import CentralizedUAV, CentralizedUSV
from .distributed import DistributedUAV, DistributedUSV


AGENTS = {"centralized": (CentralizedUAV, CentralizedUSV),
          "distributed": (DistributedUAV, DistributedUSV),
          "cascade": (CascadeUAV, CascadeUSV)}


def make_agent(role: str, config: Config, solvers: SolverFactory, algorithm: str | None = None,
               realtime: bool = False):
    """The agent of ``role`` ('uav' or 'usv'); only its own solvers are built."""
    algorithm = algorithm or config.algorithm
    if algorithm not in AGENTS:
        raise ConfigError(f"algorithm: must be one of {', '.join(AGENTS)}, got {algorithm!r}")
    cls = AGENTS[algorithm][role == "usv"]
    if algorithm == "cascade":
        return cls(config, solvers, realtime)
    return cls() if cls is CentralizedUSV else cls(config, solvers)


def make_agents(config: Config, solvers: SolverFactory, algorithm: str | None = None,
                realtime: bool = False):
    """(UAV agent, USV agent) of ``algorithm`` (default: the config's)."""
    return tuple(make_agent(role, config, solvers, algorithm, realtime) for role in ("uav", "usv"))


__all__ = ["AGENTS", "StepOutput", "UAVMeasurement", "SolverFactory", "make_agent", "make_agents"]
