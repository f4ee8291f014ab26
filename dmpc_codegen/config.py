"""Validated run configuration: YAML ──► typed dataclasses with the paper's defaults.

One schema serves every use: ``configs/paper.yaml`` holds the paper's parameters, and a
scenario file is the same schema, optionally starting from a base file with ``extends:``.
Unknown keys, wrong types and impossible values raise :class:`ConfigError` whose message
starts with the key path (``safety.d_s: must be greater than safety.d_l (1.0), got 0.5``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Optional, Union

import numpy as np
import yaml

from .errors import ConfigError

ALGORITHMS = ("centralized", "distributed", "cascade")


def _vec(*values: float, length: int | None = None) -> Any:
    """A list-valued field with a default and, in its metadata, the required length."""
    return field(default_factory=lambda: list(values), metadata={"length": length or len(values)})


def _fail(path: str, message: str) -> None:
    raise ConfigError(f"{path}: {message}")


def _require_positive(obj: Any, path: str, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        if value <= 0:
            _fail(f"{path}{name}", f"must be positive, got {value}")


def _require_nonnegative(obj: Any, path: str, *names: str) -> None:
    for name in names:
        values = getattr(obj, name)
        for value in values if isinstance(values, list) else [values]:
            if value < 0:
                _fail(f"{path}{name}", f"must be non-negative, got {values}")


def _require_bounds(obj: Any, path: str, name: str) -> None:
    lower, upper = getattr(obj, name)
    if lower > upper:
        _fail(f"{path}{name}", f"lower bound {lower} is greater than upper bound {upper}")


@dataclass
class VerticalParams:
    """UAV vertical model ż = w, ẇ = (k_w w_cmd − w)/τ_w and its landing constraints."""

    tau_w: float = 0.4
    """τ_w (s): time constant of the vertical speed response to w_cmd."""
    k_w: float = 1.0
    """k_w: steady-state gain from w_cmd to the vertical speed w."""
    speed_bounds: list[float] = _vec(-1.0, 1.0)
    """[w_min, w_max] (m/s): bounds on the vertical speed w (soft) and on w_cmd (hard)."""
    k_l: float = 0.2
    """k_l (1/s): touchdown constraint slope, −w ≤ k_l·h − w_min_land."""
    w_min_land: float = -0.3
    """w_min_land (m/s): vertical speed allowed at touchdown (h = 0) is w ≥ w_min_land."""

    def _validate(self, path: str) -> None:
        _require_positive(self, path, "tau_w", "k_w")
        _require_nonnegative(self, path, "k_l")
        _require_bounds(self, path, "speed_bounds")


@dataclass
class UAVParams:
    """UAV horizontal model ṗ = v, v̇ = −k_d v + a* and its bounds."""

    drag: list[float] = _vec(0.1, 0.1)
    """[k_dx, k_dy] (1/s): linear drag of the horizontal velocity."""
    max_acceleration: float = 5.0
    """|a*| bound (m/s²) on each component of the commanded acceleration (hard)."""
    max_speed: float = 5.0
    """|v| bound (m/s) on each horizontal velocity component (soft, slack-penalized)."""
    vertical: VerticalParams = field(default_factory=VerticalParams)
    """Vertical motion model and landing constraints."""

    def _validate(self, path: str) -> None:
        _require_nonnegative(self, path, "drag")
        _require_positive(self, path, "max_acceleration", "max_speed")


@dataclass
class USVParams:
    """USV horizontal model ṗ = v, v̇ = −k_d v + a, bounds and secondary objective m_b."""

    drag: list[float] = _vec(0.5, 0.5)
    """[k_dx, k_dy] (1/s): linear drag of the boat's velocity."""
    max_acceleration: float = 3.0
    """|a| bound (m/s²) on each component of the boat's acceleration (hard)."""
    max_speed: float = 3.0
    """|v| bound (m/s) on each boat velocity component (soft, slack-penalized)."""
    desired_velocity: Optional[list[float]] = field(default=None, metadata={"length": 2})
    """[vx, vy] (m/s) tracked by the secondary objective m_b, or null to disable m_b."""
    desired_velocity_weight: float = 1000.0
    """Weight of m_b on (v − v_des) per component; unused when desired_velocity is null."""

    def _validate(self, path: str) -> None:
        _require_nonnegative(self, path, "drag", "desired_velocity_weight")
        _require_positive(self, path, "max_acceleration", "max_speed")


@dataclass
class CostParams:
    """Weights of problems (1)–(3): Q = diag(q,q,0,0), R = r·I, terminal P = Q."""

    position_weight: float = 1.0
    """q: weight on each component of the horizontal position difference x_h − x_b."""
    input_weight: float = 0.1
    """r: weight on each horizontal acceleration input (UAV and USV)."""
    height_weight: float = 1.0
    """Q_v[0,0]: weight on the height h, gated by b[k] in problem (2)."""
    vertical_input_weight: float = 0.1
    """R_v: weight on w_cmd in problem (2)."""
    slack_weight: float = 1000.0
    """Linear weight on each velocity-bound slack (exact penalty)."""
    safety_slack_weight: float = 1000.0
    """Linear weight on the safety-region and touchdown slacks of problem (2)."""
    slack_quadratic_weight: float = 1000.0
    """Quadratic weight on every slack: strictly convex in them, and far better conditioned
    for OSQP than a purely linear penalty (vertical QP: ~45 instead of ~270 iterations)."""

    def _validate(self, path: str) -> None:
        for name in (f.name for f in dataclasses.fields(self)):
            _require_nonnegative(self, path, name)


@dataclass
class TrackingWeights:
    """Weights of one inner tracking problem (4): l_in = ‖x − x_ref‖²_Q + ‖u − u_ref‖²_R."""

    state_weights: list[float]
    """Diagonal of Q_in, one per state (also the terminal weight j_in)."""
    input_weights: list[float]
    """Diagonal of R_in, one per input."""

    def _validate(self, path: str) -> None:
        _require_nonnegative(self, path, "state_weights", "input_weights")


@dataclass
class InnerParams:
    """Weights of the inner problems (4) of the cascade algorithm, σ ∈ {h, b, v}."""

    h: TrackingWeights = field(default_factory=lambda: TrackingWeights(
        [10.0, 10.0, 1.0, 1.0], [0.1, 0.1]))
    """UAV horizontal tracking weights (states p_x, p_y, u, v; inputs a_x, a_y)."""
    b: TrackingWeights = field(default_factory=lambda: TrackingWeights(
        [10.0, 10.0, 1.0, 1.0], [0.1, 0.1]))
    """USV tracking weights (states p_x, p_y, v_x, v_y; inputs a_x, a_y)."""
    v: TrackingWeights = field(default_factory=lambda: TrackingWeights(
        [10.0, 1.0], [0.1]))
    """UAV vertical tracking weights (states h, w; input w_cmd)."""

    def _validate(self, path: str) -> None:
        for name, (nx, nu) in {"h": (4, 2), "b": (4, 2), "v": (2, 1)}.items():
            weights: TrackingWeights = getattr(self, name)
            if len(weights.state_weights) != nx:
                _fail(f"{path}{name}.state_weights", f"must have {nx} entries, got "
                      f"{len(weights.state_weights)}")
            if len(weights.input_weights) != nu:
                _fail(f"{path}{name}.input_weights", f"must have {nu} entries, got "
                      f"{len(weights.input_weights)}")


@dataclass
class SafetyParams:
    """Safety region of Fig. 2: h ≥ h_s·clip((d − d_l)/(d_s − d_l), 0, 1)."""

    h_s: float = 4.0
    """h_s (m): safe height, required whenever the horizontal distance d ≥ d_s."""
    d_s: float = 2.0
    """d_s (m): distance below which descent is allowed and b = 1."""
    d_l: float = 1.0
    """d_l (m): distance below which the UAV may go down to the deck (h ≥ 0)."""
    stale_guard_s: Optional[float] = None
    """After this long (s) without a message from the USV, the UAV solves (2) with d̄ ≥ d_s
    (b̄ = 0) and so climbs to or holds at h_s; null: no guard in simulation (the paper's
    algorithms), 1 s or N steps, whichever is shorter, in deployed agents."""

    def _validate(self, path: str) -> None:
        _require_positive(self, path, "h_s")
        _require_nonnegative(self, path, "d_l")
        if self.stale_guard_s is not None:
            _require_positive(self, path, "stale_guard_s")
        if self.d_s <= self.d_l:
            _fail(f"{path}d_s", f"must be greater than {path}d_l ({self.d_l}), got {self.d_s}")


@dataclass
class SolverParams:
    """OSQP settings shared by the interpreted and the generated solvers."""

    eps_abs: float = 1e-3
    """Absolute tolerance of OSQP's termination criterion."""
    eps_rel: float = 1e-3
    """Relative tolerance of OSQP's termination criterion."""
    max_iter: int = 4000
    """Maximum number of ADMM iterations; reaching it is reported as MAX_ITER (a failure)."""
    rho: float = 0.1
    """Initial ADMM step size ρ."""
    adaptive_rho: bool = True
    """Adapt ρ during the solve (compiled out of generated 'vectors' solvers)."""
    polish: bool = False
    """Run OSQP's solution polishing."""
    warm_start: bool = True
    """Start each solve from the previous solution."""
    check_termination: int = 5
    """Check the termination criterion every this many iterations."""
    shift_warm_start: bool = True
    """Warm-start each solve from the previous iterate moved along the horizon by the steps
    elapsed (same optimum; problem (2) needs ~10 instead of ~50–70 ADMM iterations and the
    horizon benchmark's max N grows 1.2–1.8×); false: OSQP's plain warm start."""

    def _validate(self, path: str) -> None:
        _require_positive(self, path, "eps_abs", "eps_rel", "max_iter", "rho",
                          "check_termination")

    def osqp_settings(self) -> dict[str, Any]:
        """The settings as keyword arguments of ``osqp.OSQP.setup`` (OSQP 1.x names)."""
        settings = dataclasses.asdict(self)
        del settings["shift_warm_start"]  # ours, not OSQP's (see backends/warm_start.py)
        settings["polishing"] = settings.pop("polish")
        settings["warm_starting"] = settings.pop("warm_start")
        return settings


@dataclass
class UAVInitial:
    """UAV initial state."""

    position: list[float] = _vec(0.0, 0.0, 7.0)
    """[x, y, z] (m); z is the height above the deck."""
    velocity: list[float] = _vec(0.0, 0.0, 0.0)
    """[vx, vy, vz] (m/s)."""

    def _validate(self, path: str) -> None:
        if self.position[2] < 0:
            _fail(f"{path}position", f"height must be non-negative, got {self.position[2]}")


@dataclass
class USVInitial:
    """USV initial state."""

    position: list[float] = _vec(-6.0, 6.0)
    """[x, y] (m)."""
    velocity: list[float] = _vec(0.0, 0.0)
    """[vx, vy] (m/s)."""


@dataclass
class InitialParams:
    """Initial states of both vehicles (the reference start by default)."""

    uav: UAVInitial = field(default_factory=UAVInitial)
    """UAV initial position and velocity."""
    usv: USVInitial = field(default_factory=USVInitial)
    """USV initial position and velocity."""

    def x_h(self) -> np.ndarray:
        """x_h[0] = [p_x, p_y, u, v] of the UAV."""
        return np.array(self.uav.position[:2] + self.uav.velocity[:2], dtype=float)

    def x_v(self) -> np.ndarray:
        """x_v[0] = [h, w] of the UAV."""
        return np.array([self.uav.position[2], self.uav.velocity[2]], dtype=float)

    def x_b(self) -> np.ndarray:
        """x_b[0] = [p_x, p_y, v_x, v_y] of the USV."""
        return np.array(self.usv.position + self.usv.velocity, dtype=float)


@dataclass
class Dropout:
    """A communication break: nothing is delivered either way in [start_s, start_s+duration_s)."""

    start_s: float
    """Start of the break (s since the start of the run)."""
    duration_s: float
    """Length of the break (s)."""

    def _validate(self, path: str) -> None:
        _require_nonnegative(self, path, "start_s", "duration_s")


@dataclass
class CommsParams:
    """Link between the vehicles (both directions)."""

    dropouts: list[Dropout] = field(default_factory=list)
    """Communication breaks."""
    loss_probability: float = 0.0
    """Probability that any single message is lost (Bernoulli, seeded)."""
    delay_steps: int = 0
    """Extra delay of every delivered message, in sample periods."""

    def _validate(self, path: str) -> None:
        if not 0.0 <= self.loss_probability <= 1.0:
            _fail(f"{path}loss_probability", f"must be in [0, 1], got {self.loss_probability}")
        _require_nonnegative(self, path, "delay_steps")


@dataclass
class Config:
    """Everything a run needs: vehicles, costs, safety region, solver and scenario."""

    sample_time: float = 0.05
    """T_s (s): sample period of the controllers and the ZOH discretization."""
    algorithm: Literal["centralized", "distributed", "cascade"] = "distributed"
    """Which algorithm runs: 1 centralized, 2 distributed, 3 cascade distributed."""
    horizon: int = 100
    """N: prediction horizon of problems (1)–(3) (the outer horizon in the cascade)."""
    outer_horizon: Optional[int] = 170
    """N of the cascade's outer problems (3) and (2); null means ``horizon``."""
    inner_horizon: int = 60
    """N_in: horizon of the inner tracking problems (4) of the cascade."""
    outer_period: int = 5
    """c: the cascade's outer problems are solved every c sample periods."""
    duration_s: float = 40.0
    """Longest simulated time (s); the run ends earlier when the UAV lands."""
    landing_tolerance_m: float = 0.05
    """Landed when the height above the deck is at most this while d < d_l."""
    seed: int = 0
    """Seed of every random draw of a run (message loss)."""
    uav: UAVParams = field(default_factory=UAVParams)
    """UAV model and bounds."""
    usv: USVParams = field(default_factory=USVParams)
    """USV model, bounds and secondary objective."""
    cost: CostParams = field(default_factory=CostParams)
    """Weights of problems (1)–(3)."""
    inner: InnerParams = field(default_factory=InnerParams)
    """Weights of the inner problems (4)."""
    safety: SafetyParams = field(default_factory=SafetyParams)
    """Safety region."""
    solver: SolverParams = field(default_factory=SolverParams)
    """OSQP settings."""
    initial: InitialParams = field(default_factory=InitialParams)
    """Initial states."""
    comms: CommsParams = field(default_factory=CommsParams)
    """Communication link."""

    def _validate(self, path: str) -> None:
        _require_positive(self, path, "sample_time", "outer_period", "duration_s",
                          "landing_tolerance_m")
        for name in ("horizon", "inner_horizon", "outer_horizon"):
            value = getattr(self, name)
            if value is not None and value < 2:
                _fail(name, f"must be at least 2, got {value}")
        if self.inner_horizon < self.outer_period:
            # The outer problem starts from the inner plan's state c steps ahead.
            _fail("inner_horizon", f"must be at least outer_period ({self.outer_period}), "
                  f"got {self.inner_horizon}")

    def plan_horizon(self, algorithm: str | None = None) -> int:
        """N of the plans ``algorithm`` exchanges: the outer horizon in the cascade."""
        if (algorithm or self.algorithm) == "cascade":
            return self.outer_horizon or self.horizon
        return self.horizon

    def to_dict(self) -> dict[str, Any]:
        """The resolved configuration as plain data (what ``check`` prints)."""
        return dataclasses.asdict(self)


# Sections that change the QPs; the scenario (initial states, comms, ...) does not.
PROBLEM_SECTIONS = ("sample_time", "uav", "usv", "cost", "inner", "safety", "solver")


def config_hash(config: Config) -> str:
    """SHA-256 of the parts of ``config`` that define the QPs and their solver settings."""
    data = {key: config.to_dict()[key] for key in PROBLEM_SECTIONS}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


# ---------------------------------------------------------------------------------------
# Loading: YAML text ──► merged dict (extends) ──► dataclasses (types) ──► validation
# ---------------------------------------------------------------------------------------

def load_config(path: str | Path | None = None) -> Config:
    """Load, merge (``extends:``) and validate a YAML config; ``None`` gives the defaults."""
    if path is None:
        return config_from_dict({})
    path = Path(path)
    try:
        return config_from_dict(_load_merged(path, ()))
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def config_from_dict(data: dict[str, Any]) -> Config:
    """Build and validate a :class:`Config` from already-parsed data."""
    config = _build(Config, data, "")
    _validate_tree(config, "")
    return config


def _read_yaml(path: Path) -> dict[str, Any]:
    if not path.exists():
        raise ConfigError("no such file")
    if not path.is_file():
        raise ConfigError("not a file")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        raise ConfigError(f"YAML syntax error at line {mark.line + 1}, column "
                          f"{mark.column + 1}: {exc.problem}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"YAML error: {exc}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"the top level must be a mapping, got {type(data).__name__}")
    return data


def _load_merged(path: Path, chain: tuple[Path, ...]) -> dict[str, Any]:
    resolved = path.resolve()
    if resolved in chain:
        raise ConfigError(f"extends: cycle through {path}")
    data = _read_yaml(path)
    base = data.pop("extends", None)
    if base is None:
        return data
    if not isinstance(base, str):
        raise ConfigError(f"extends: must be a file path, got {base!r}")
    base_path = Path(base) if Path(base).is_absolute() else path.parent / base
    try:
        base_data = _load_merged(base_path, chain + (resolved,))
    except ConfigError as exc:
        raise ConfigError(f"extends: {base_path}: {exc}") from None
    return _merge(base_data, data)


def _merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """Key-by-key override: nested mappings merge, everything else replaces."""
    merged = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def _type_name(tp: Any) -> str:
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(
        tp, getattr(tp, "__name__", str(tp)))


def _build(cls: type, data: Any, path: str) -> Any:
    if not isinstance(data, dict):
        _fail(path.rstrip(".") or "config", f"must be a mapping, got {data!r}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        key = unknown[0]
        _fail(f"{path}{key}", f"unknown key; valid keys are: {', '.join(fields)}")
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, value in data.items():
        kwargs[name] = _convert(value, hints[name], f"{path}{name}", fields[name].metadata)
    missing = [name for name, f in fields.items() if name not in kwargs
               and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    if missing:
        _fail(f"{path}{missing[0]}", "required key is missing")
    return cls(**kwargs)


def _convert(value: Any, tp: Any, path: str, metadata: Any) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is Union:  # Optional[X]
        if value is None:
            return None
        return _convert(value, next(a for a in args if a is not type(None)), path, metadata)
    if origin is Literal:
        if value not in args:
            _fail(path, f"must be one of {', '.join(map(str, args))}, got {value!r}")
        return value
    if origin is list:
        if not isinstance(value, list):
            _fail(path, f"must be a list, got {value!r}")
        length = metadata.get("length")
        if length is not None and len(value) != length:
            _fail(path, f"must have {length} entries, got {len(value)}")
        return [_convert(item, args[0], f"{path}[{i}]", {}) for i, item in enumerate(value)]
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, f"{path}.")
    return _scalar(value, tp, path)


def _scalar(value: Any, tp: type, path: str) -> Any:
    ok = {
        float: isinstance(value, (int, float)) and not isinstance(value, bool),
        int: isinstance(value, int) and not isinstance(value, bool),
        bool: isinstance(value, bool),
        str: isinstance(value, str),
    }[tp]
    if not ok:
        _fail(path, f"must be {_type_name(tp)}, got {value!r}")
    if tp is float:
        value = float(value)
        if value != value or value in (float("inf"), float("-inf")):
            _fail(path, f"must be finite, got {value}")
    return value


def _validate_tree(obj: Any, path: str) -> None:
    """Validate children first so that messages name the innermost offending key."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        items = value if isinstance(value, list) else [value]
        for i, item in enumerate(items):
            if dataclasses.is_dataclass(item):
                suffix = f"[{i}]" if isinstance(value, list) else ""
                _validate_tree(item, f"{path}{f.name}{suffix}.")
    validate = getattr(obj, "_validate", None)
    if validate is not None:
        validate(path)
