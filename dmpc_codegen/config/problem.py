"""Schema sections that shape the QPs: ``cost:``, ``inner:``, ``safety:``, ``solver:``."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import model_validator

from .fields import ConfigModel, Range, RuleError, Weight, sequence

Distance = Annotated[float, Range(ge=0, le=1000.0)]
"""A distance or height (m) of the safety region: 0 ≤ d ≤ 1000."""

class CostParams(ConfigModel):
    """Weights of problems (1)–(3): Q = diag(q,q,0,0), R = r·I, terminal P = Q."""

    position_weight: Weight = 1.0
    """q: weight on each component of the horizontal position difference x_h − x_b."""
    input_weight: Weight = 0.1
    """r: weight on each horizontal acceleration input (UAV and USV)."""
    height_weight: Weight = 1.0
    """Q_v[0,0]: weight on the height h, gated by b[k] in problem (2)."""
    vertical_input_weight: Weight = 0.1
    """R_v: weight on w_cmd in problem (2)."""
    slack_weight: Weight = 1000.0
    """Linear weight on each velocity-bound slack (exact penalty)."""
    safety_slack_weight: Weight = 1000.0
    """Linear weight on the safety-region and touchdown slacks of problem (2)."""
    slack_quadratic_weight: Weight = 1000.0
    """Quadratic weight on every slack: strictly convex in them, and far better conditioned
    for OSQP than a purely linear penalty (vertical QP: ~45 instead of ~270 iterations)."""

class TrackingWeights(ConfigModel):
    """Weights of one inner tracking problem (4): l_in = ‖x − x_ref‖²_Q + ‖u − u_ref‖²_R."""

    state_weights: sequence(Weight, 4)
    """Diagonal of Q_in, one per state (also the terminal weight j_in)."""
    input_weights: sequence(Weight, 2)
    """Diagonal of R_in, one per input."""

_TRACKING_SIZES = {"h": (4, 2), "b": (4, 2), "v": (2, 1)}

class InnerParams(ConfigModel):
    """Weights of the inner problems (4) of the cascade algorithm, σ ∈ {h, b, v}."""

    h: TrackingWeights = TrackingWeights(state_weights=(10.0, 10.0, 1.0, 1.0),
                                         input_weights=(0.1, 0.1))
    """UAV horizontal tracking weights (states p_x, p_y, u, v; inputs a_x, a_y)."""
    b: TrackingWeights = TrackingWeights(state_weights=(10.0, 10.0, 1.0, 1.0),
                                         input_weights=(0.1, 0.1))
    """USV tracking weights (states p_x, p_y, v_x, v_y; inputs a_x, a_y)."""
    v: TrackingWeights = TrackingWeights(state_weights=(10.0, 1.0), input_weights=(0.1,))
    """UAV vertical tracking weights (states h, w; input w_cmd)."""

    @model_validator(mode="after")
    def _sizes_match_the_models(self) -> InnerParams:
        for name, (nx, nu) in _TRACKING_SIZES.items():
            weights: TrackingWeights = getattr(self, name)
            for key, size in (("state_weights", nx), ("input_weights", nu)):
                if len(getattr(weights, key)) != size:
                    raise RuleError(f"{name}.{key}", f"must have {size} entries, got "
                                    f"{len(getattr(weights, key))}")
        return self

class SafetyParams(ConfigModel):
    """Safety region of Fig. 2: h ≥ h_s·clip((d − d_l)/(d_s − d_l), 0, 1)."""

    h_s: Annotated[float, Range(gt=0, le=1000.0)] = 4.0
    """h_s (m): safe height, required whenever the horizontal distance d ≥ d_s."""
    d_s: Distance = 2.0
    """d_s (m): distance below which descent is allowed and b = 1."""
    d_l: Distance = 1.0
    """d_l (m): distance below which the UAV may go down to the deck (h ≥ 0)."""
    stale_guard_s: Annotated[float, Range(gt=0, le=3600.0)] | None = None
    """After this long (s) without a message from the USV, the UAV solves (2) with d̄ ≥ d_s
    (b̄ = 0) and so climbs to or holds at h_s; null: no guard in simulation (the paper's
    algorithms), 1 s or N steps, whichever is shorter, in deployed agents."""
    backoff_m: Annotated[float, Range(ge=0, le=1000.0)] = 0.1
    """Margin (m) problems (2) and the cascade's inner vertical problem keep inside the safety
    region where d ≥ d_l, h ≥ h_min(d) + backoff_m (none inside the landing disc, where h ≥ 0
    must stay reachable); 0: the paper's constraint. 0.1 m: 30× the solver's grazing, and
    the prediction error of early plans after a break (README: Safety margin)."""
    require_usv_plan: bool = False
    """true: until the UAV holds a plan (centralized: a state) that the USV sent in this
    session, problems (2) and (4) plan with d̄ ≥ d_s — the UAV holds at or climbs to h_s
    instead of descending on the USV's assumed start state; false: the paper's algorithms."""

    @model_validator(mode="after")
    def _landing_disc_inside_descent_disc(self) -> SafetyParams:
        # The region's ramp divides by d_s − d_l; defaults count (a lone d_l: 3.0 must fail).
        if self.d_s <= self.d_l:
            raise RuleError("d_s", f"must be greater than {{prefix}}d_l ({self.d_l}), "
                            f"got {self.d_s}")
        return self

class SolverParams(ConfigModel):
    """OSQP settings shared by the interpreted and the generated solvers."""

    eps_abs: Annotated[float, Range(gt=0, le=1.0)] = 1e-3
    """Absolute tolerance of OSQP's termination criterion."""
    eps_rel: Annotated[float, Range(gt=0, le=1.0)] = 1e-3
    """Relative tolerance of OSQP's termination criterion."""
    max_iter: Annotated[int, Range(gt=0, le=10_000_000)] = 4000
    """Maximum number of ADMM iterations; reaching it is reported as MAX_ITER (a failure)."""
    rho: Annotated[float, Range(gt=0, le=1e6)] = 0.1
    """Initial ADMM step size ρ."""
    adaptive_rho: bool = True
    """Adapt ρ during the solve (compiled out of generated 'vectors' solvers)."""
    polish: bool = False
    """Run OSQP's solution polishing."""
    warm_start: bool = True
    """Start each solve from the previous solution."""
    check_termination: Annotated[int, Range(gt=0, le=10_000_000)] = 5
    """Check the termination criterion every this many iterations."""
    shift_warm_start: bool = True
    """Warm-start each solve from the previous iterate moved along the horizon by the steps
    elapsed (same optimum; problem (2) needs ~10 instead of ~50–70 ADMM iterations and the
    horizon benchmark's max N grows 1.2–1.8×); false: OSQP's plain warm start."""

    def osqp_settings(self) -> dict[str, Any]:
        """The settings as keyword arguments of ``osqp.OSQP.setup`` (OSQP 1.x names)."""
        settings = self.model_dump()
        del settings["shift_warm_start"]  # ours, not OSQP's (see backends/warm_start.py)
        settings["polishing"] = settings.pop("polish")
        settings["warm_starting"] = settings.pop("warm_start")
        return settings
