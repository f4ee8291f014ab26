"""bench step: per-step times pooled over landings, step 0 apart; the CLI table; solver reuse."""

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from dmpc_codegen.bench import step_times
from dmpc_codegen.cli import main


def _tiny_scenario(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(f"extends: {Path('configs/scenarios/nominal.yaml').resolve()}\n"
                    "horizon: 12\nouter_horizon: 12\ninner_horizon: 6\nouter_period: 3\n")
    return str(path)


def test_step_row_pools_every_step_but_the_first_of_each_landing():
    rng = np.random.default_rng(0)
    landings = [{"uav": list(rng.uniform(0, 5, n)), "usv": list(rng.uniform(0, 1, n)),
                 "outer": [], "landed": True} for n in (30, 41)]
    row = step_times.step_row(("x/nominal.yaml", "distributed", "python"), landings)
    pooled = np.concatenate([landings[0]["uav"][1:], landings[1]["uav"][1:]])
    assert row["steps"] == 69 and row["scenario"] == "nominal" and row["outer"] is None
    assert row["uav"]["median"] == pytest.approx(np.median(pooled))
    assert row["uav"]["p99"] == pytest.approx(np.percentile(pooled, 99))
    assert row["uav"]["max"] == pytest.approx(pooled.max())
    assert row["uav_step0"] == pytest.approx(np.median([l["uav"][0] for l in landings]))


def test_bench_step_prints_one_row_per_algorithm_and_backend(tmp_path):
    scenario = _tiny_scenario(tmp_path)
    result = CliRunner().invoke(main, ["bench", "step", "--config", scenario, "--landings", "1",
                                       "--backends", "python,piqp", "--algorithms",
                                       "distributed,cascade"])
    assert result.exit_code == 0, result.output
    rows = [line for line in result.stdout.splitlines() if line.startswith("| tiny")]
    assert [r.split(" | ")[1:3] for r in rows] == [["distributed", "python"], ["distributed", "piqp"],
                                                   ["cascade", "python"], ["cascade", "piqp"]]
    cascade = rows[2].split(" | ")
    assert cascade[-1].strip(" |") != "–"  # the cascade's outer times are reported


def test_bench_step_rejects_an_unknown_backend():
    result = CliRunner().invoke(main, ["bench", "step", "--backends", "python,fortran"])
    assert result.exit_code == 2 and "fortran" in result.output


@pytest.mark.slow
def test_bench_step_compiles_a_solver_set_once_and_reuses_it(tmp_path):
    scenario, root = _tiny_scenario(tmp_path), tmp_path / "solvers"
    args = ["bench", "step", "--config", scenario, "--landings", "1", "--backends", "compiled",
            "--algorithms", "distributed", "--solver-dir", str(root)]
    first = CliRunner().invoke(main, args)
    assert first.exit_code == 0, first.output
    (folder,) = root.iterdir()
    assert sorted(p.name for p in folder.iterdir() if p.is_dir()) == [
        "distributed_uav_N12", "distributed_usv_N12", "vertical_N12"]
    again = CliRunner().invoke(main, args)
    assert again.exit_code == 0 and again.stderr.count("skipped") == 3, again.stderr
