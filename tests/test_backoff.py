"""Constraint back-off (safety.backoff_m) and the cascade's inner safety rows ."""


import numpy as np
import pytest

from dmpc_codegen.agents import UAVMeasurement
from dmpc_codegen.agents.cascade import CascadeUAV
from dmpc_codegen.agents.commands import horizontal_distances
from dmpc_codegen.agents.messages import TrajectoryMessage
from dmpc_codegen.backends import InterpretedSolver
from dmpc_codegen.config import SolverParams, config_from_dict, load_config
from dmpc_codegen.problems import build_problem
from dmpc_codegen.safety import min_height
from dmpc_codegen.sim.simulator import simulate

from .helpers.safety import true_margins

NOMINAL = "configs/scenarios/nominal.yaml"
NOMINAL_CONFIG = load_config(NOMINAL)  # read once: the randomized landings override it 100 times
PRECISE = SolverParams(eps_abs=1e-7, eps_rel=1e-7, max_iter=20000, polish=True)


def settled_height(d: float, backoff: float) -> float:
    """Where problem (2) holds the UAV at a constant distance d (b = 1 pulls it down)."""
    config = config_from_dict({"safety": {"backoff_m": backoff}})
    qp = build_problem("vertical", config, 120)
    solver = InterpretedSolver(qp, PRECISE)
    start = float(min_height(d, config.safety)) + 0.5
    result = solver.solve(qp.pack_theta(x0=[start, 0.0], d=np.full(121, d), b=np.ones(121)))
    return float(qp.unpack(result.z)["x"][-1, 0])


@pytest.mark.parametrize("d, bound", [(1.5, 2.0), (1.0, 0.0), (3.0, 4.0)])
def test_vertical_plan_keeps_the_backoff_outside_the_landing_disc(d, bound):
    assert settled_height(d, 0.0) == pytest.approx(bound, abs=1e-4)
    # d = d_l is the edge of the landing disc: the back-off applies (h_min jumps to 0 below it).
    assert settled_height(d, 0.07) == pytest.approx(bound + 0.07, abs=1e-4)


def test_vertical_plan_reaches_the_deck_inside_the_landing_disc():
    assert settled_height(0.99, 0.07) == pytest.approx(0.0, abs=1e-4)


def test_cascade_inner_vertical_uses_the_newest_usv_plan():
    """The inner vertical problem's d̄: the inner horizontal plan against the USV plan that
    arrived this step, not the one the outer reference was planned against."""
    config = load_config(NOMINAL).with_overrides({"outer_horizon": 30, "inner_horizon": 10})
    thetas = []
    from dmpc_codegen.backends import solver_factory
    base = solver_factory("python", config)

    def solvers(name, n):
        solver = base(name, n)
        if name == "inner_v":
            solve = solver.solve
            solver.solve = lambda theta: (thetas.append(solver.qp.theta_layout.unpack(
                theta.copy())), solve(theta))[1]
        return solver

    uav = CascadeUAV(config, solvers)
    measured = UAVMeasurement(np.zeros(4), np.array([5.0, 0.0]))
    plan = np.column_stack([np.linspace(-3, 0, 31), np.full(31, 1.0), np.ones(31), np.zeros(31)])
    try:
        uav.step(0, measured, [])
        uav.step(1, measured, [])
        uav.step(2, measured, [TrajectoryMessage("usv", 1, plan)])  # between outer cycles
    finally:
        uav.close()
    expected = horizontal_distances(uav.inner_h.previous.x, plan[1:12])
    np.testing.assert_allclose(thetas[-1]["d"], expected)


def early_dropout_case(backoff: float | None = None):
    """The issue's case: USV 23 m away, link delay 2 steps, a 2.8 s break from 0.15 s."""
    config = load_config(NOMINAL).with_overrides({
        "initial.usv.position": [23 / np.sqrt(2), 23 / np.sqrt(2)],
        "usv.desired_velocity": [0.0, 0.0], "comms.delay_steps": 2,
        "comms.dropouts": [{"start_s": 0.15, "duration_s": 2.8}]})
    return config if backoff is None else config.with_overrides({"safety.backoff_m": backoff})


def test_cascade_enters_danger_region_after_early_dropout_regression():
    """Before the fix the outer reference, planned on the USV plan sent before the break,
    descended ~2 steps early and the inner loop followed it: −8.8 cm for 2 steps."""
    result = simulate(early_dropout_case(backoff=0.0), "cascade")
    assert result.summary["landed"]
    assert true_margins(result.rows, result.config.safety).min() > -2e-3  # solver tolerance only, without back-off
    result = simulate(early_dropout_case(), "cascade")  # the default back-off
    assert result.summary["landed"] and result.summary["safety_violation_steps"] == 0
    assert true_margins(result.rows, result.config.safety).min() >= 0.0


def random_landing(seed: int):
    """A random landing: geometry, USV velocity (m_b on), start height, link delay 0–2 steps
    and a dropout of 0.5–4 s: early (from [(1 + delay)·T_s, 1 s]) for odd seeds, with
    loss 0–30 % (half the runs) before and after a later dropout for even seeds.

    An early break starts once the first plans can have arrived, and those are not lost: a
    UAV that has never heard the USV takes it to hold its initial position and descends onto
    that phantom (measured: −0.6 m with a 3.7 s break), which is the stale-plan guard's case
    (safety.stale_guard_s), not the back-off's.
    """
    rng = np.random.default_rng(seed)
    r, bearing = rng.uniform(3, 25), rng.uniform(0, 2 * np.pi)
    speed, heading = rng.uniform(0, 1.5), rng.uniform(0, 2 * np.pi)
    height = float(rng.uniform(4, 10))
    delay = int(rng.integers(0, 3))
    loss = float(rng.choice([0.0, rng.uniform(0, 0.3)]))
    delivered = (1 + delay) * NOMINAL_CONFIG.sample_time
    start = rng.uniform(delivered, 1.0) if seed % 2 else rng.uniform(0, 8)
    return NOMINAL_CONFIG.with_overrides({
        "initial.usv.position": [float(r * np.cos(bearing)), float(r * np.sin(bearing))],
        "usv.desired_velocity": [float(speed * np.cos(heading)), float(speed * np.sin(heading))],
        "initial.uav.position": [0.0, 0.0, height], "comms.delay_steps": delay,
        "comms.loss_probability": 0.0 if seed % 2 else loss,
        "comms.dropouts": [{"start_s": float(start), "duration_s": float(rng.uniform(0.5, 4))}],
        "seed": seed})


def random_landing_margin(seed: int, algorithm: str) -> tuple[dict, float]:
    """The summary and the worst true margin of one random landing (run in a pool worker)."""
    result = simulate(random_landing(seed), algorithm)
    return result.summary, float(true_margins(result.rows, result.config.safety).min())


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ["distributed", "cascade"])
def test_randomized_landings_keep_true_margins_with_default_backoff(algorithm, landing_pool):
    margins = {}
    seeds = range(50)
    flown = landing_pool.map(random_landing_margin, seeds, [algorithm] * len(seeds))
    for seed, (summary, margin) in zip(seeds, flown):
        assert summary["landed"], (seed, summary)
        margins[seed] = margin
    worst = min(margins, key=margins.get)
    assert margins[worst] >= 0.0, (worst, margins[worst])
