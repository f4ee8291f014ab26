"""scripts/sweep_solver_settings.py: the grid becomes one bench replay variant per
combination, each with the base entries, after the reference."""

import importlib.util
from pathlib import Path

import pytest

from dmpc_codegen.bench.problem_replay import parse_variant

SCRIPT = Path(__file__).parents[1] / "scripts" / "sweep_solver_settings.py"


def _script():
    spec = importlib.util.spec_from_file_location("sweep_solver_settings", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_grid_combination_is_a_variant_with_the_base_entries():
    made = _script().variants(["relax_initial_rows=true"], ["rho=0.1,1.0", "alpha=1.6,1.8"],
                              "default:")
    assert made[0] == "default:"
    entries = [parse_variant(v)[1] for v in made[1:]]
    assert sorted((e["rho"], e["alpha"]) for e in entries) == \
        [(0.1, 1.6), (0.1, 1.8), (1.0, 1.6), (1.0, 1.8)]
    assert all(e["relax_initial_rows"] is True for e in entries)
    assert len({parse_variant(v)[0] for v in made}) == len(made)  # labels tell them apart


def test_a_grid_axis_without_values_is_refused():
    with pytest.raises(SystemExit, match="--grid 'rho'"):
        _script().variants([], ["rho"], "default:")
