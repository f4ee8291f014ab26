"""The simulation's fast paths, taken for speed, compute exactly what the plain ones do.

Each shortcut taken for speed — the SX expansion of the QP data function, one-pass θ packing
and data validation, the deck kept per step, the quadrotor's buffered RK4 call — is checked
against the plain computation it replaces, bit for bit where the results feed the controllers.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dmpc_codegen.backends.validation import _plainly_valid, first_violation, invalid_data
from dmpc_codegen.bench.speed import speed_row
from dmpc_codegen.config import load_config
from dmpc_codegen.problems import PROBLEM_NAMES, build_problem
from dmpc_codegen.qp import INFINITY, QPData
from dmpc_codegen.world.quadrotor import QuadrotorPlant
from dmpc_codegen.world.sea import Sea
from dmpc_codegen.world.streams import world_rng

ROOT = Path(__file__).resolve().parents[1]
CONFIG = load_config(ROOT / "configs/scenarios/nominal.yaml")
N = 12


def _random_theta(qp, rng):
    """A θ near the nominal one (b̄ kept in [0, 1] so that P stays convex)."""
    theta = qp.nominal_theta()
    theta += rng.normal(0, 0.3, theta.size)
    if "b" in qp.theta_layout.names:
        b = qp.theta_layout["b"]
        theta[b.offset:b.offset + b.size] = rng.uniform(0, 1, b.size)
    return theta


@pytest.mark.parametrize("name", PROBLEM_NAMES)
def test_qp_data_through_the_sx_expansion_equal_the_mx_function(name):
    qp = build_problem(name, CONFIG, N)
    rng = np.random.default_rng(1)
    for _ in range(3):
        theta = _random_theta(qp, rng)
        data = qp.evaluate(theta)
        plain = [np.array(v).ravel() for v in qp.data_function.call([theta])]
        fast = [data.q, data.l, data.u] + ([data.Px] if data.Px is not None else [])
        assert len(fast) == len(plain)
        for a, b in zip(fast, plain):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("name", PROBLEM_NAMES)
def test_one_pass_theta_packing_equals_the_checked_packing(name):
    layout = build_problem(name, CONFIG, N).theta_layout
    rng = np.random.default_rng(2)
    arrays = {f.name: rng.normal(size=f.shape) for f in layout.fields}
    np.testing.assert_array_equal(layout.pack(**arrays), layout._pack_checked(arrays))
    # Listed as Python lists (not arrays) they pack the same way.
    lists = {k: v.tolist() for k, v in arrays.items()}
    np.testing.assert_array_equal(layout.pack(**lists), layout._pack_checked(arrays))


def _corruptions(data: QPData, qp):
    """Copies of valid QP data, each breaking (or probing the edge of) one rule."""
    eq_rows, stage_row = qp.n_equality, qp.n_equality + 1

    def edited(field, index, value, other=None):
        copy = QPData(data.q.copy(), data.l.copy(), data.u.copy(),
                      None if data.Px is None else data.Px.copy())
        getattr(copy, field)[index] = value
        if other is not None:
            getattr(copy, other[0])[index] = other[1]
        return copy

    yield edited("q", 3, np.nan)
    yield edited("q", 3, INFINITY)
    yield edited("q", 3, -INFINITY)
    yield edited("q", 3, 1e29)  # valid
    yield edited("l", stage_row, -INFINITY)  # valid: absent
    yield edited("u", stage_row, INFINITY)  # valid: absent
    yield edited("l", stage_row, -1e31)
    yield edited("u", stage_row, np.nan)
    yield edited("l", stage_row, data.u[stage_row] + 1.0)
    yield edited("l", stage_row, INFINITY, ("u", INFINITY))
    yield edited("l", stage_row, -INFINITY, ("u", -INFINITY))
    yield edited("l", stage_row, 2.0, ("u", 2.0))  # valid: a fixed stage row
    yield edited("u", eq_rows - 1, data.l[eq_rows - 1] + 1.0)  # a declared equality opened
    if data.Px is not None:
        yield edited("Px", qp.p_diagonal[2], -1.0)
        yield edited("Px", 0, np.inf)
    yield data


@pytest.mark.parametrize("name", ["vertical", "distributed_usv"])
def test_fast_validation_accepts_exactly_what_the_rules_accept(name):
    qp = build_problem(name, CONFIG, N)
    data = qp.evaluate(qp.nominal_theta())
    verdicts = []
    for case in _corruptions(data, qp):
        for target in (qp, None):
            slow = first_violation(case, target)
            assert _plainly_valid(case, target) == (slow is None)
            assert invalid_data(case, target) == slow
            verdicts.append(slow is None)
    assert any(verdicts) and not all(verdicts)  # both branches were exercised


def _sea_params(hs: float):
    return load_config(ROOT / "configs/scenarios/sea_state_3.yaml").with_overrides(
        {"world": {"sea": {"significant_wave_height_m": hs}}}).world.sea


DECK_FIELDS = ("heave", "roll", "pitch", "pad_height", "pad_vertical_speed")


@pytest.mark.parametrize("hs", [0.9, 0.0])
def test_deck_at_one_time_equals_the_vectorized_deck(hs):
    sea = Sea(_sea_params(hs), world_rng(3, "sea"), 2.0, 0.3)
    times = np.arange(0, 5, 0.05)
    vectorized = sea.deck(times)
    for i, t in enumerate(times):
        first, again = sea.deck_at(float(t)), sea.deck_at(float(t))
        assert again is first  # kept for the step
        plain = sea.deck(float(t))
        for name in DECK_FIELDS:
            assert float(getattr(first, name)) == pytest.approx(getattr(vectorized, name)[i],
                                                                abs=1e-12)
            if hs > 0:  # bit for bit the scalar evaluation (calm: zeros of either sign)
                assert float(getattr(first, name)) == float(getattr(plain, name))
    if hs == 0.0:
        assert all(float(getattr(sea.deck_at(t), name)) == 0.0
                   for t in times for name in DECK_FIELDS)


def test_buffered_quadrotor_step_equals_the_plain_function_call():
    config = load_config(ROOT / "configs/scenarios/calm_quadrotor_rtk.yaml")
    plant = QuadrotorPlant(config, config.world.uav, [0.0, 1.0, 5.0], [0.5, 0.0, -0.2])
    rng = np.random.default_rng(4)
    for _ in range(20):
        command, wind = rng.normal(0, 1, 3), rng.normal(0, 2, 3)
        before = plant.x.copy()
        setpoint = plant.attitude_setpoints(command)
        expected = np.asarray(plant._step(before, setpoint, wind)).ravel()
        after = plant.step(command, wind)
        np.testing.assert_array_equal(after, expected)  # loops with lag: nothing overwritten


def test_speed_row_aggregates_simulated_over_cpu_seconds():
    runs = [{"simulated_s": 10.0, "cpu_s": 1.0, "wall_s": 4.0, "algorithm": "distributed"},
            {"simulated_s": 12.0, "cpu_s": 2.0, "wall_s": 4.0, "algorithm": "distributed"},
            {"simulated_s": 9.0, "cpu_s": 0.5, "wall_s": 3.0, "algorithm": "distributed"}]
    row = speed_row("configs/scenarios/everything.yaml", runs)
    assert row["scenario"] == "everything" and row["runs"] == 3
    assert row["cpu_realtime_factor"] == pytest.approx(31.0 / 3.5)
    assert row["wall_realtime_factor"] == pytest.approx(31.0 / 11.0)
    assert row["per_run"] == pytest.approx((6.0, 10.0, 18.0))


def test_cli_bench_speed_prints_both_scenarios_side_by_side(tmp_path):
    calm, rough = tmp_path / "calm.yaml", tmp_path / "rough.yaml"
    calm.write_text(f"extends: {ROOT / 'configs/scenarios/nominal.yaml'}\nhorizon: 20\n"
                    "duration_s: 0.5\n")
    rough.write_text(f"extends: {ROOT / 'configs/scenarios/everything.yaml'}\nhorizon: 20\n"
                     "duration_s: 0.5\n")
    result = subprocess.run([sys.executable, "-m", "dmpc_codegen.cli", "bench", "speed",
                             "--config", str(calm), "--config", str(rough), "--seeds", "2",
                             "--repeats", "1"], capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert lines[0].startswith("| scenario | algorithm | runs | simulated (s) | CPU (s)")
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in lines[2:]]
    assert [r[:3] for r in rows] == [["calm", "distributed", "2"], ["rough", "distributed", "2"]]
    for r in rows:
        simulated, cpu = float(r[3]), float(r[4])
        assert simulated == pytest.approx(1.0)  # 2 seeds × 0.5 s, nobody lands that fast
        assert float(r[6]) == pytest.approx(simulated / cpu, rel=0.02)  # CPU s printed to 1 ms
