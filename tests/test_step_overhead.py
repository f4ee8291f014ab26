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
