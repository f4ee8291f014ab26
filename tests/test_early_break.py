"""No descent on an assumed boat: a link break before the USV's first plan reaches the UAV."""

from __future__ import annotations

import numpy as np
import pytest

from dmpc_codegen.config import load_config
from dmpc_codegen.safety import min_height
from dmpc_codegen.sim.simulator import simulate

from .helpers.selection import selected_values

EARLY_BREAK = load_config("configs/scenarios/nominal.yaml").with_overrides({
    "usv.desired_velocity": [1.0, 1.0], "duration_s": 25.0,
    "comms.dropouts": [{"start_s": 0.0, "duration_s": 4.0}]})


def worst_margin(result) -> float:
    """min over the run of h − h_min(d), from the logged true states."""
    s = result.config.safety
    d = np.hypot([r["uav_x"] - r["usv_x"] for r in result.rows],
                 [r["uav_y"] - r["usv_y"] for r in result.rows])
    return float(np.min(np.array([r["uav_h"] for r in result.rows]) - min_height(d, s)))


ALGORITHMS = ["centralized", "distributed", "cascade"]


def early_break_landing(algorithm: str, require_usv_plan: bool) -> tuple[dict, float, float]:
    """Summary, worst margin and lowest height while blind (t < 4 s) of one EARLY_BREAK run."""
    config = EARLY_BREAK.with_overrides({"safety.require_usv_plan": require_usv_plan})
    result = simulate(config, algorithm)
    blind = min(r["uav_h"] for r in result.rows if r["t"] < 4.0)
    return result.summary, worst_margin(result), blind


@pytest.fixture(scope="module")
def early_breaks(request, landing_pool):
    """The selected algorithms' landings at once, on both cores: {(algorithm, rule on): future}."""
    return {(a, rule): landing_pool.submit(early_break_landing, a, rule)
            for a in selected_values(request, "algorithm") for rule in (False, True)}


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_uav_holds_at_h_s_until_the_usv_is_heard_after_a_break_from_the_start(algorithm,
                                                                              early_breaks):
    _, assumed_margin, _ = early_breaks[algorithm, False].result()
    assert assumed_margin < -0.5  # the paper's rule descends onto the assumed start
    summary, margin, blind = early_breaks[algorithm, True].result()
    assert summary["landed"], summary
    assert summary["safety_violation_steps"] == 0
    assert margin >= -1e-6
    assert blind >= EARLY_BREAK.safety.h_s - 0.2  # it stayed up while it knew nothing


@pytest.mark.slow
@pytest.mark.parametrize("draw", range(6))
def test_randomized_early_breaks_cause_no_violation_with_the_rule(draw):
    rng = np.random.default_rng(1000 + draw)
    # Centralized is left out: once it has heard the USV, a break still leaves it predicting the
    # USV with commands the USV never gets (the paper's point, Sect. 4), which no rule on the
    # first message changes.
    algorithm = ["distributed", "cascade"][draw % 2]
    config = load_config("configs/scenarios/nominal.yaml").with_overrides({
        "horizon": 60, "outer_horizon": 80, "inner_horizon": 40, "duration_s": 30.0,
        "initial.usv.position": rng.uniform(-12, 12, 2).round(2).tolist(),
        "usv.desired_velocity": rng.uniform(-1.5, 1.5, 2).round(2).tolist(),
        "comms.dropouts": [{"start_s": round(float(rng.uniform(0.0, 0.6)), 2),
                            "duration_s": round(float(rng.uniform(1.0, 4.0)), 2)}],
        "safety.require_usv_plan": True})
    result = simulate(config, algorithm)
    assert result.summary["safety_violation_steps"] == 0, result.summary
    assert worst_margin(result) >= -1e-6
