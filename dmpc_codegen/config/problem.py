"""Schema sections that shape the QPs: ``cost:``, ``inner:``, ``safety:``, ``solver:``."""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal

from pydantic import model_serializer, model_validator

from .fields import ConfigModel, Range, RuleError, Weight, sequence
from .later import undumped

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
    distance_backoff_m: Annotated[float, Range(ge=0, le=1000.0)] = 0.0
    """δ (m): problems (2) and (4) plan with d̄ + δ instead of the predicted distance d̄, so
    the safety region holds while the true distance exceeds the predicted one by up to δ
    (the position estimates' error, a gust's push within a step); the UAV then reaches
    h = 0 only where d̄ < d_l − δ. 0: the paper's d̄ (README: Safety margin)."""
    require_usv_plan: bool = False
    """true: until the UAV holds a plan (centralized: a state) that the USV sent in this
    session, problems (2) and (4) plan with d̄ ≥ d_s — the UAV holds at or climbs to h_s
    instead of descending on the USV's assumed start state; false: the paper's algorithms."""
    max_wind_mps: Annotated[float, Range(gt=0, le=100.0)] | None = None
    """Operating limit: while the UAV's estimated wind (|d̂_h| / k_d, needs
    ``estimation.disturbance: on``) exceeds this (m/s), problems (2) and (4) plan with
    d̄ ≥ d_s — the UAV holds at h_s instead of starting or continuing its final descent;
    null: no limit."""
    max_wind_hold_s: Annotated[float, Range(ge=0, le=3600.0)] = 0.0
    """With ``max_wind_mps``: the UAV keeps holding until the estimated wind has stayed
    within the limit for this long (s) — the limit compares the largest estimate of the
    last ``max_wind_hold_s``, so a lull between gusts does not start a descent the next gust
    blows off the pad; 0: the estimate of this step."""

    @model_validator(mode="after")
    def _landing_disc_inside_descent_disc(self) -> SafetyParams:
        # The region's ramp divides by d_s − d_l; defaults count (a lone d_l: 3.0 must fail).
        if self.d_s <= self.d_l:
            raise RuleError("d_s", f"must be greater than {{prefix}}d_l ({self.d_l}), "
                            f"got {self.d_s}")
        if self.distance_backoff_m >= self.d_l:
            # d̄ + δ < d_l would never hold: the UAV could not plan a touchdown at all.
            raise RuleError("distance_backoff_m", f"must be less than {{prefix}}d_l "
                            f"({self.d_l}), got {self.distance_backoff_m}")
        return self

Tolerance = Annotated[float, Range(gt=0, le=1.0)]
MaxIter = Annotated[int, Range(gt=0, le=10_000_000)]
Rho = Annotated[float, Range(gt=0, le=1e6)]
Sigma = Annotated[float, Range(gt=0, le=1e6)]
Alpha = Annotated[float, Range(gt=0, lt=2.0)]
Interval = Annotated[int, Range(ge=0, le=10_000_000)]
CheckInterval = Annotated[int, Range(gt=0, le=10_000_000)]
ScalingIterations = Annotated[int, Range(ge=0, le=100)]

_OPTIONAL_OSQP = ("sigma", "alpha", "adaptive_rho_interval", "scaling")
"""OSQP settings left out of ``osqp_settings`` while null (OSQP's defaults apply), so the
generated solvers' manifests of configs that do not set them stay as they were."""


class _LaterKeys(ConfigModel):
    """A section whose keys registered ``DUMPS`` in config/later.py (under its ``SECTION``)
    are left out of its dumps while null, so that a config that does not set them dumps, and
    hashes, as it did before they existed: campaign folders' base digests and run records
    (``campaign run --resume``, ``campaign replay``), the deployed agents' config digest and
    the QP config hash."""

    SECTION: ClassVar[str] = ""

    @model_serializer(mode="wrap")
    def _without_unset_later_keys(self, handler) -> dict[str, Any]:
        data = handler(self)
        for key in undumped(self.SECTION):
            if data.get(key, 0) is None:
                del data[key]
        return data


class ProblemSolverParams(_LaterKeys):
    """Solver choice and settings of one problem (``solver.problems.<name>``); every null
    key inherits the ``solver:`` section's value (or the command's ``--backend``)."""

    SECTION = "solver.problems.*"

    backend: Literal["python", "compiled", "piqp"] | None = None
    """Backend of this problem's solver, whatever the command's ``--backend`` (null: that)."""
    rho: Rho | None = None
    """Initial ADMM step size ρ."""
    sigma: Sigma | None = None
    """OSQP's σ (regularization of P in the KKT system)."""
    alpha: Alpha | None = None
    """OSQP's relaxation parameter α ∈ (0, 2)."""
    adaptive_rho: bool | None = None
    """Adapt ρ during the solve."""
    adaptive_rho_interval: Interval | None = None
    """ADMM iterations between ρ updates (0: OSQP chooses)."""
    check_termination: CheckInterval | None = None
    """Check the termination criterion every this many iterations."""
    scaling: ScalingIterations | None = None
    """Ruiz scaling iterations of the problem data (0: no scaling)."""
    eps_abs: Tolerance | None = None
    """Absolute tolerance."""
    eps_rel: Tolerance | None = None
    """Relative tolerance."""
    max_iter: MaxIter | None = None
    """Maximum number of ADMM iterations."""
    polish: bool | None = None
    """Run OSQP's solution polishing."""
    duality_gap_eps: Tolerance | None = None
    """PIQP's duality-gap tolerances (abs and rel), for the piqp backend and the fallback."""
    piqp_kkt_solver: Literal["sparse_multistage", "sparse_ldlt"] | None = None
    """PIQP's KKT factorization, for the piqp backend and the fallback."""
    fallback: Literal["piqp"] | None = None
    """'piqp': where this problem's OSQP solver stops without a solution (its ``max_iter``
    reached, ...), the same θ is solved by PIQP and that is applied (backends/fallback.py);
    null: a failed solve is a failure."""
    relax_initial_rows: bool | None = None
    """Give the stage-0 rows on the state alone (soft speed, safety, touchdown) bounds that
    never bind: exact for the plan (x_0 is fixed), and no slack forced by a measured x_0
    outside a soft bound (problems/formulations.py). Null/false: the paper's rows."""


class VerticalSolverParams(ProblemSolverParams):
    """``solver.problems.vertical``: problem (2)'s entry, with its own reformulation key."""

    height_gate: Literal["cost", "bounds"] | None = None
    """How b̄ gates the height cost: 'cost' (null), the paper's b[k]·Q_v·h² (P depends on b̄:
    a change of b̄ refactors the KKT system); 'bounds', Q_v·e² with e ≥ h where b[k] = 1 (P,
    A and the KKT system independent of θ; same optimum, problems/formulations.py)."""


FORMULATION_KEYS = ("backend", "fallback", "relax_initial_rows", "height_gate")
"""Keys of a problem entry that choose the QP or the backend, not OSQP settings."""


class ProblemSolvers(ConfigModel):
    """``solver.problems``: per-problem solver choice and settings, by problem name."""

    centralized: ProblemSolverParams | None = None
    """Problem (1)."""
    vertical: VerticalSolverParams | None = None
    """Problem (2)."""
    distributed_uav: ProblemSolverParams | None = None
    """Problem (3), UAV side."""
    distributed_usv: ProblemSolverParams | None = None
    """Problem (3), USV side."""
    inner_h: ProblemSolverParams | None = None
    """Problem (4), UAV horizontal."""
    inner_b: ProblemSolverParams | None = None
    """Problem (4), USV."""
    inner_v: ProblemSolverParams | None = None
    """Problem (4), UAV vertical."""

    def overrides(self, problem: str) -> dict[str, Any]:
        """The keys set for ``problem`` (none for a problem without an entry)."""
        entry = getattr(self, problem, None)
        return {} if entry is None else {k: v for k, v in entry.model_dump().items()
                                         if v is not None}


class SolverParams(_LaterKeys):
    """OSQP settings shared by the interpreted and the generated solvers."""

    SECTION = "solver"

    eps_abs: Tolerance = 1e-3
    """Absolute tolerance of OSQP's termination criterion."""
    eps_rel: Tolerance = 1e-3
    """Relative tolerance of OSQP's termination criterion."""
    max_iter: MaxIter = 4000
    """Maximum number of ADMM iterations; reaching it is reported as MAX_ITER (a failure)."""
    rho: Rho = 0.1
    """Initial ADMM step size ρ."""
    adaptive_rho: bool = True
    """Adapt ρ during the solve (compiled out of generated 'vectors' solvers)."""
    polish: bool = False
    """Run OSQP's solution polishing."""
    warm_start: bool = True
    """Start each solve from the previous solution."""
    check_termination: CheckInterval = 5
    """Check the termination criterion every this many iterations."""
    shift_warm_start: bool = True
    """Warm-start each solve from the previous iterate moved along the horizon by the steps
    elapsed (same optimum; problem (2) needs ~10 instead of ~50–70 ADMM iterations and the
    horizon benchmark's max N grows 1.2–1.8×); false: OSQP's plain warm start."""
    sigma: Sigma | None = None
    """OSQP's σ; null: OSQP's default (1e-6)."""
    alpha: Alpha | None = None
    """OSQP's relaxation parameter α ∈ (0, 2); null: OSQP's default (1.6)."""
    adaptive_rho_interval: Interval | None = None
    """ADMM iterations between ρ updates; null: OSQP's default (0, its own choice)."""
    scaling: ScalingIterations | None = None
    """Ruiz scaling iterations; null: OSQP's default (10)."""
    duality_gap_eps: Tolerance | None = None
    """PIQP's duality-gap tolerances; null: PIQP's own (1e-8 abs, 1e-9 rel). Not OSQP's."""
    piqp_kkt_solver: Literal["sparse_multistage", "sparse_ldlt"] | None = None
    """PIQP's KKT factorization; null: sparse_multistage (block-tridiagonal). sparse_ldlt
    (a sparse LDLᵀ of the whole KKT matrix) took ×0.6 (N = 100) to ×0.25 (N = 2000) the
    time of sparse_multistage per iteration on problem (2). Not OSQP's."""
    problems: ProblemSolvers = ProblemSolvers()
    """Per-problem backend and settings (``solver.problems.vertical.rho: 1.0``, ...); a key
    not set there is this section's value for every problem."""

    def for_problem(self, problem: str) -> SolverParams:
        """The settings problem ``problem`` is solved with: this section, overridden by
        ``problems.<problem>`` (its backend aside, see :meth:`backend_for`)."""
        overrides = self.problems.overrides(problem)
        for key in FORMULATION_KEYS:
            overrides.pop(key, None)
        return self.model_copy(update={**overrides, "problems": ProblemSolvers()})

    def fallback_for(self, problem: str) -> str | None:
        """``problems.<problem>.fallback``: the backend solving what OSQP fails, None if none."""
        return self.problems.overrides(problem).get("fallback")

    def backend_for(self, problem: str) -> str | None:
        """``problems.<problem>.backend``: the backend the config requires, None if any."""
        return self.problems.overrides(problem).get("backend")

    def osqp_settings(self) -> dict[str, Any]:
        """The settings as keyword arguments of ``osqp.OSQP.setup`` (OSQP 1.x names)."""
        settings = self.model_dump()
        del settings["shift_warm_start"]  # ours, not OSQP's (see backends/warm_start.py)
        del settings["problems"]  # resolved by for_problem before a solver is made
        for key in ("duality_gap_eps", "piqp_kkt_solver"):  # PIQP's (backends/piqp_solver.py)
            settings.pop(key, None)
        for key in _OPTIONAL_OSQP:
            if settings[key] is None:
                del settings[key]
        settings["polishing"] = settings.pop("polish")
        settings["warm_starting"] = settings.pop("warm_start")
        return settings
