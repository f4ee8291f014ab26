"""UAV and USV agents for Algorithms 1–3: pure step functions with no I/O."""

from __future__ import annotations

from ..config import Config
from ..errors import ConfigError
from .base import SolverFactory, StepOutput, UAVMeasurement
from .cascade import CascadeUAV, CascadeUSV
from .centralized import CentralizedUAV, CentralizedUSV
from .distributed import DistributedUAV, DistributedUSV


def make_agents(config: Config, solvers: SolverFactory, algorithm: str | None = None,
                realtime: bool = False):
    """(UAV agent, USV agent) of ``algorithm`` (default: the config's)."""
    algorithm = algorithm or config.algorithm
    if algorithm == "centralized":
        return CentralizedUAV(config, solvers), CentralizedUSV()
    if algorithm == "distributed":
        return DistributedUAV(config, solvers), DistributedUSV(config, solvers)
    if algorithm == "cascade":
        return (CascadeUAV(config, solvers, realtime), CascadeUSV(config, solvers, realtime))
    raise ConfigError(f"algorithm: must be one of centralized, distributed, cascade, got {algorithm!r}")


__all__ = ["StepOutput", "UAVMeasurement", "SolverFactory", "make_agents"]
