"""scripts/profile_uav_step.py (exclusive per-phase timers) and scripts/same_landings.py (two
trees' landings compared bit for bit)."""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

SCRIPTS = Path(__file__).parents[1] / "scripts"


def _script(name):
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _spin(seconds):
    end = time.thread_time() + seconds
    while time.thread_time() < end:
        pass


def test_a_phase_is_charged_its_own_time_not_its_nested_phases():
    profile = _script("profile_uav_step")
    phases = profile.Phases()
    work = SimpleNamespace(inner=lambda: _spin(0.03))

    def outer():
        _spin(0.02)
        work.inner()

    work.outer = outer
    phases.wrap(work, "inner", "inner")
    phases.wrap(work, "outer", "outer")
    began = time.thread_time()
    work.outer()
    total = time.thread_time() - began
    phases.end_step()
    (step,) = phases.steps
    assert step["inner"] == pytest.approx(0.03, abs=0.005)
    assert step["outer"] == pytest.approx(0.02, abs=0.005)
    assert step["outer"] + step["inner"] == pytest.approx(total, abs=0.002)


def test_the_profile_of_a_short_landing_has_every_step_and_the_tail_facts(monkeypatch):
    from dmpc_codegen.agents import distributed
    from dmpc_codegen.config import load_config

    profile = _script("profile_uav_step")
    for attr, _ in profile.MODULE_PHASES:  # the timers are undone after the test
        monkeypatch.setattr(distributed, attr, getattr(distributed, attr))
    for attr, _ in profile.TIMING_PHASES:
        monkeypatch.setattr(profile.touchdown_window, attr, getattr(profile.touchdown_window, attr))
    config = load_config("configs/scenarios/nominal.yaml").with_overrides(
        {"horizon": 12, "duration_s": 2.0})
    phases, seen = profile.Phases(), {}
    profile.instrument_module(phases, seen, coarse=False)
    facts = profile.fly(config, "python", None, phases, seen)
    assert len(facts) == len(phases.steps) == 40
    assert all(f["it2"] > 0 and f["it3"] > 0 and f["fallback"] == 0 for f in facts)
    assert all(s["(2) OSQP solve"] > 0 and s["(3) θ pack"] > 0 for s in phases.steps)
    table = profile.tables(phases.steps[1:], facts[1:])
    assert "| turn total |" in table and "| tail (≥ p99) (1) |" in table


def _landings(path, values, keys=("a", "b")):
    np.savez(path, **{"distributed/0/keys": np.array(keys),
                      "distributed/0/values": np.asarray(values, dtype=float)})
    return str(path)


def test_same_landings_tells_identical_rows_from_a_one_bit_difference(tmp_path, capsys):
    same = _script("same_landings")
    rows = [[1.0, np.nan], [0.1 + 0.2, 3.0]]
    a = _landings(tmp_path / "a.npz", rows)
    assert same.compare(SimpleNamespace(a=a, b=_landings(tmp_path / "b.npz", rows))) == 0
    assert "distributed/0: identical" in capsys.readouterr().out
    changed = [[1.0, np.nan], [0.1 + 0.2, np.nextafter(3.0, 4.0)]]
    assert same.compare(SimpleNamespace(a=a, b=_landings(tmp_path / "c.npz", changed))) == 1
    assert "DIFFERENT (first differing column b)" in capsys.readouterr().out
    longer = _landings(tmp_path / "d.npz", rows + [[0.0, 0.0]])
    assert same.compare(SimpleNamespace(a=a, b=longer)) == 1
