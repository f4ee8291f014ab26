"""The root model :class:`Config`: top-level keys, the sections and the rules between them."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError, model_validator

from ..errors import ConfigError
from .fields import MAX_STEPS, ConfigModel, Horizon, Range, RuleError
from .estimation import EstimationParams
from .loader import load_data
from .messages import config_error
from .overrides import apply_overrides
from .landing import LandingParams
from .later import QP_HASH, without_later_keys
from .problem import CostParams, InnerParams, SafetyParams, SolverParams
from .scenario import CommsParams, InitialParams
from .vehicles import UAVParams, USVParams
from .world import WorldParams, world_rule

ALGORITHMS = ("centralized", "distributed", "cascade")

Algorithm = Literal["centralized", "distributed", "cascade"]


class Config(ConfigModel):
    """Everything a run needs: vehicles, costs, safety region, solver and scenario."""

    sample_time: Annotated[float, Range(gt=0), Range(ge=1e-4, le=10.0)] = 0.05
    """T_s (s): sample period of the controllers and the ZOH discretization, 0.1 ms … 10 s."""
    algorithm: Algorithm = "distributed"
    """Which algorithm runs: 1 centralized, 2 distributed, 3 cascade distributed."""
    horizon: Horizon = 100
    """N: prediction horizon of problems (1)–(3) (the outer horizon in the cascade)."""
    outer_horizon: Horizon | None = 170
    """N of the cascade's outer problems (3) and (2), at least inner_horizon; null means
    ``horizon``."""
    inner_horizon: Horizon = 60
    """N_in: horizon of the inner tracking problems (4) of the cascade."""
    outer_period: Annotated[int, Range(gt=0, le=1000)] = 5
    """c: the cascade's outer problems are solved every c sample periods (c ≤ inner_horizon)."""
    plan_relaxation: Annotated[float, Range(gt=0, le=1.0)] = 1.0
    """α ∈ (0, 1] of the exchanged-plan relaxation x̂ ← αx̂_new + (1−α)x̂_prev (Algorithms 2–3,
    both vehicles); 1 = the paper (each plan replaces the last). Below 1 it damps the cascade's
    plan-swap limit cycle without m_b (agents/relaxation.py)."""
    duration_s: Annotated[float, Range(gt=0, le=86_400.0)] = 40.0
    """Longest simulated time (s); the run ends earlier when the UAV lands. At most
    200000 steps (duration_s / sample_time)."""
    landing_tolerance_m: Annotated[float, Range(gt=0, le=0.5)] = 0.05
    """Landed when the height above the deck is at most this (≤ 0.5 m) while d < d_l."""
    seed: Annotated[int, Range(ge=0, lt=2**64)] = 0
    """Seed of every random draw of a run (message loss): 0 ≤ seed < 2⁶⁴."""
    uav: UAVParams = Field(default_factory=UAVParams)
    """UAV model and bounds."""
    usv: USVParams = Field(default_factory=USVParams)
    """USV model, bounds and secondary objective."""
    cost: CostParams = Field(default_factory=CostParams)
    """Weights of problems (1)–(3)."""
    inner: InnerParams = Field(default_factory=InnerParams)
    """Weights of the inner problems (4)."""
    safety: SafetyParams = Field(default_factory=SafetyParams)
    """Safety region."""
    solver: SolverParams = Field(default_factory=SolverParams)
    """OSQP settings."""
    initial: InitialParams = Field(default_factory=InitialParams)
    """Initial states."""
    comms: CommsParams = Field(default_factory=CommsParams)
    """Communication link."""
    world: WorldParams = Field(default_factory=WorldParams)
    """Physics of the simulated world."""
    estimation: EstimationParams = Field(default_factory=EstimationParams)
    """Disturbance estimation (offset-free MPC); off by default."""
    landing: LandingParams = Field(default_factory=LandingParams)
    """The deck the UAV plans against: fixed (the paper) or predicted by the USV."""

    @model_validator(mode="after")
    def _horizons_fit_together(self) -> Config:
        if self.inner_horizon < self.outer_period:
            # The outer problem starts from the inner plan's state c steps ahead.
            raise RuleError("inner_horizon", f"must be at least outer_period "
                            f"({self.outer_period}), got {self.inner_horizon}")
        if self.plan_horizon("cascade") < self.inner_horizon:
            # The inner problems track the outer plan over their whole horizon.
            key = "outer_horizon" if self.outer_horizon is not None else "horizon"
            raise RuleError(key, f"must be at least inner_horizon ({self.inner_horizon})"
                            f"{' (outer_horizon is null)' if key == 'horizon' else ''}, "
                            f"got {self.plan_horizon('cascade')}")
        return self

    @model_validator(mode="after")
    def _run_fits(self) -> Config:
        steps = self.steps()
        if steps > MAX_STEPS:
            raise RuleError("duration_s", f"must be at most {MAX_STEPS} sample periods "
                            f"({MAX_STEPS * self.sample_time:g} s at sample_time "
                            f"{self.sample_time:g}), got {steps} steps")
        if self.safety.stale_guard_s is not None:
            given = int(round(self.safety.stale_guard_s / self.sample_time))
            minimum = minimum_guard_steps(self, self.algorithm)
            if given < minimum:
                raise RuleError("safety.stale_guard_s", guard_message(self, self.algorithm,
                                                                      given))
        return self

    @model_validator(mode="after")
    def _wind_limit_has_an_estimate(self) -> Config:
        if self.safety.max_wind_mps is not None and self.estimation.disturbance != "on":
            # The limit is checked against the estimated wind; without one it would never act.
            raise RuleError("safety.max_wind_mps", "needs estimation.disturbance: on (the "
                            "wind is estimated from the disturbance), got estimation."
                            f"disturbance: {self.estimation.disturbance}")
        if self.landing.observe_own_vertical and self.estimation.disturbance != "on":
            # It changes what the disturbance observer takes; without one it would never act.
            raise RuleError("landing.observe_own_vertical", "needs estimation.disturbance: on "
                            "(it feeds the vertical disturbance observer), got estimation."
                            f"disturbance: {self.estimation.disturbance}")
        return self

    @model_validator(mode="after")
    def _world_fits_the_sample_period(self) -> Config:
        rule = world_rule(self.world, self.uav, self.sample_time)
        if rule is not None:
            raise RuleError(*rule)
        return self

    def steps(self) -> int:
        """Sample periods of the longest run: round(duration_s / T_s)."""
        return int(round(self.duration_s / self.sample_time))

    def plan_horizon(self, algorithm: str | None = None) -> int:
        """N of the plans ``algorithm`` exchanges: the outer horizon in the cascade."""
        if (algorithm or self.algorithm) == "cascade":
            return self.outer_horizon or self.horizon
        return self.horizon

    @classmethod
    def from_data(cls, data: Any) -> Config:
        """Build and validate a config from already-parsed data (one-line ConfigError)."""
        if not isinstance(data, dict):
            raise ConfigError(f"config: must be a mapping, got {data!r}")
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            raise config_error(exc, cls) from None

    def to_dict(self) -> dict[str, Any]:
        """The resolved configuration as plain data (what ``check`` prints; lists, not tuples)."""
        return self.model_dump(mode="json")

    def with_overrides(self, overrides: dict[str, Any]) -> Config:
        """A new, revalidated config with ``{"a.b": value, "comms.dropouts[0].start_s": 3.0}``
        applied; raises :class:`~dmpc_codegen.errors.ConfigError` naming the key."""
        return Config.from_data(apply_overrides(self.to_dict(), overrides))


config_from_dict = Config.from_data
"""Same as :meth:`Config.from_data`."""


def load_config(path: str | Path | None = None) -> Config:
    """Load, merge (``extends:``) and validate a YAML config; ``None`` gives the defaults."""
    if path is None:
        return Config.from_data({})
    path = Path(path)
    try:
        return Config.from_data(load_data(path))
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def minimum_guard_steps(config: Config, algorithm: str) -> int:
    """Fewest steps of silence the stale-plan guard may wait: messages arrive 1 + delay steps
    after they are sent, every c steps in the cascade; a shorter wait fires on a perfect link."""
    period = config.outer_period if algorithm == "cascade" else 1
    return period + 1 + config.comms.delay_steps


def guard_message(config: Config, algorithm: str, given: int) -> str:
    """Why a guard of ``given`` steps is too short for ``algorithm`` (without the key)."""
    minimum = minimum_guard_steps(config, algorithm)
    return (f"must cover at least {minimum} steps ({minimum * config.sample_time:g} s: "
            f"message period + delivery) for {algorithm}, got {given} steps")


# Sections that change the QPs; the scenario (initial states, comms, ...) does not.
PROBLEM_SECTIONS = ("sample_time", "uav", "usv", "cost", "inner", "safety", "solver",
                    "estimation", "landing")


def config_hash(config: Config) -> str:
    """SHA-256 of the parts of ``config`` that define the QPs and their solver settings."""
    # Keys added since solvers were generated, at their default, are left out (config/later.py).
    data = without_later_keys(config, QP_HASH)
    data = {key: data[key] for key in PROBLEM_SECTIONS}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()
