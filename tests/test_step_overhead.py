"""The UAV step's Python made cheaper without changing a number: each shortcut equals what it
replaces, and a landing flown with the old forms is the same landing to the last bit."""

from __future__ import annotations

import numpy as np
import pytest

from dmpc_codegen.agents import commands
from dmpc_codegen.backends import compiled, interpreted
from dmpc_codegen.config import load_config
from dmpc_codegen.sim.simulator import simulate


def _block_shift(qp, z, y, n):
    """The shift as the block formula (the stage layout of qp.py, block by block)."""
    N, nx = qp.horizon, qp.spec.nx

    def blocks(v, count):
        return v.reshape(count, -1)[np.minimum(np.arange(count) + n, count - 1)].ravel()

    z, y = np.asarray(z, dtype=float), np.asarray(y, dtype=float)
    dynamics = y[nx:(N + 1) * nx].reshape(N, nx)
    return blocks(z, N + 1), np.concatenate([dynamics[min(n, N) - 1],
                                             blocks(dynamics.ravel(), N),
                                             blocks(y[(N + 1) * nx:], N + 1)])


def _norm_distances(x_h, x_b):
    return np.linalg.norm(x_h[:, :2] - x_b[:, :2], axis=1)


@pytest.mark.parametrize("rows", [1, 2, 31])
def test_horizontal_distances_are_numpys_norm_to_the_last_bit(rows):
    rng = np.random.default_rng(rows)
    x_h, x_b = rng.normal(scale=30.0, size=(rows, 4)), rng.normal(scale=30.0, size=(rows, 4))
    assert np.array_equal(commands.horizontal_distances(x_h, x_b), _norm_distances(x_h, x_b))


@pytest.mark.parametrize("algorithm", ["distributed", "centralized"])
def test_a_landing_with_the_old_shift_and_distances_is_the_same_landing(monkeypatch, algorithm):
    """Rows (every value but the timing columns) of a sea-state-3 landing at a small horizon,
    flown with the cached-gather shift and the direct distances, then with the block formula
    and np.linalg.norm: identical."""
    config = load_config("configs/scenarios/sea_state_3.yaml").with_overrides(
        {"horizon": 20, "duration_s": 4.0})

    def rows():
        run = simulate(config, algorithm)
        return [{k: v for k, v in r.items() if not k.endswith("_ms")} for r in run.rows]

    fast = rows()
    for module in (interpreted, compiled):
        monkeypatch.setattr(module, "shift_iterate", _block_shift)
    for name in ("distributed", "centralized"):
        monkeypatch.setattr(f"dmpc_codegen.agents.{name}.horizontal_distances", _norm_distances)
    assert len(fast) > 60
    assert rows() == fast


@pytest.mark.parametrize("committed", [False, True])
def test_the_distributed_uavs_problem_2_takes_the_deck_fields_it_reports_and_recomputes(committed):
    """The deck θ is computed once a step (the info's, what the stale-plan guard solves with)
    and fed to (2): equal to the info's and to the touchdown timing's fields recomputed after
    the step, waiting at the decision height and committed alike."""
    from dmpc_codegen.agents import UAVMeasurement, make_agent
    from dmpc_codegen.agents.deck import DECK_THETA, forecast_horizon
    from dmpc_codegen.agents.messages import TrajectoryMessage
    from dmpc_codegen.estimation.deck import DeckForecast

    from .helpers.recording import recording_solvers

    config = load_config("configs/scenarios/sea_state_3.yaml").with_overrides(
        {"horizon": 10, "landing.deck": "predicted"})
    solvers, recorders = recording_solvers(config)
    uav = make_agent("uav", config, solvers, "distributed")
    n = forecast_horizon(config, "distributed") + 1
    forecast = DeckForecast(0.3 * np.sin(np.arange(n) / 5), np.full(n, 0.1), np.ones(n),
                            np.full(n, 0.02), np.full(n, 0.01), np.zeros(n), config.sample_time,
                            True, 2)
    height = config.landing.decision_height_m if committed else 2.0
    out = uav.step(3, UAVMeasurement(np.zeros(4), np.array([height, 0.0])),
                   [TrajectoryMessage("usv", 2, np.zeros((11, 4)), deck=forecast)])
    assert uav.deck.timing.committed is committed
    solved = recorders["vertical"].thetas[-1]
    fresh = uav.deck.timing.fields(3, forecast, config.horizon + 1)
    for name in ("pad", "pad_margin", "floor"):
        np.testing.assert_array_equal(solved[name], out.info[DECK_THETA][name])
        np.testing.assert_array_equal(solved[name], fresh[name])
    assert solved["pad"][0, 0] == forecast.height[1] != 0.0
