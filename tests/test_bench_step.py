"""bench step: per-step times pooled over landings, step 0 apart; the CLI table; solver reuse."""

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from dmpc_codegen.bench import step_times
from dmpc_codegen.cli import main


def _tiny_scenario(tmp_path):
    """Small horizons and 3 s (60 steps, 20 outer solves of the cascade): the step times are
    what is tested, not the landing (the whole approach took 3× as long)."""
    path = tmp_path / "tiny.yaml"
    path.write_text(f"extends: {Path('configs/scenarios/nominal.yaml').resolve()}\n"
                    "horizon: 12\nouter_horizon: 12\ninner_horizon: 6\nouter_period: 3\n"
                    "duration_s: 3.0\n")
    return str(path)


def test_step_row_pools_every_step_but_the_first_of_each_landing():
    rng = np.random.default_rng(0)
    landings = [{"uav": list(rng.uniform(0, 5, n)), "usv": list(rng.uniform(0, 1, n)),
                 "uav_cpu": list(rng.uniform(0, 4, n)), "usv_cpu": list(rng.uniform(0, 1, n)),
                 "outer": [], "landed": True} for n in (30, 41)]
    row = step_times.step_row(("x/nominal.yaml", "distributed", "python"), landings)
    pooled = np.concatenate([landings[0]["uav"][1:], landings[1]["uav"][1:]])
    assert row["steps"] == 69 and row["scenario"] == "nominal" and row["outer"] is None
    assert row["uav"]["median"] == pytest.approx(np.median(pooled))
    assert row["uav"]["p99"] == pytest.approx(np.percentile(pooled, 99))
    assert row["uav"]["max"] == pytest.approx(pooled.max())
    assert row["uav_step0"] == pytest.approx(np.median([l["uav"][0] for l in landings]))
    cpu = np.concatenate([landings[0]["uav_cpu"][1:], landings[1]["uav_cpu"][1:]])
    assert row["uav_cpu"]["p99"] == pytest.approx(np.percentile(cpu, 99))


@pytest.mark.parametrize("algorithm", ["centralized", "distributed", "cascade"])
def test_a_steps_solve_cpu_time_is_its_sides_solves_and_within_its_wall_time(tmp_path,
                                                                             algorithm):
    from dmpc_codegen.config import load_config

    config = load_config(_tiny_scenario(tmp_path))
    run = step_times.timed_landing(config, algorithm, "python", None)
    assert len(run["uav_cpu"]) == len(run["uav"]) > 20
    for side in ("uav", "usv"):
        cpu, wall = np.array(run[f"{side}_cpu"]), np.array(run[side])
        assert np.all(cpu <= wall + 0.05), side  # the solves run inside the side's step
    assert min(run["uav_cpu"]) > 0  # every UAV step solves (the cascade: its inner QPs)
    usv = np.array(run["usv_cpu"])
    assert np.all(usv == 0) if algorithm == "centralized" else np.all(usv > 0)


@pytest.mark.parametrize("algorithm", ["distributed", "cascade"])
def test_a_uav_steps_cpu_time_holds_its_solves_and_is_within_its_wall_time(tmp_path, algorithm):
    """The UAV step CPU column is the whole turn's: its solves plus the Python around them
    (never less than the solves, never more than the step's wall time)."""
    from dmpc_codegen.config import load_config

    run = step_times.timed_landing(load_config(_tiny_scenario(tmp_path)), algorithm, "python", None)
    step, solves, wall = (np.array(run[key]) for key in ("uav_step_cpu", "uav_cpu", "uav"))
    assert len(step) == len(solves) == len(wall) > 20
    assert np.all(step >= solves - 1e-6) and np.all(step <= wall + 0.05)
    assert np.median(step - solves) > 0.01  # the agent's own Python is in it, ≥ 10 µs a step
    row = step_times.step_row(("x/tiny.yaml", algorithm, "python"), [run])
    assert row["uav_step_cpu"]["max"] == pytest.approx(step[1:].max())


def test_a_landing_that_touches_down_has_one_solve_cpu_time_per_step(tmp_path):
    """The touchdown's row is not seen by ``stop``: its step's CPU time is still counted (the
    3 s scenario above ends on its duration instead, where ``stop`` sees every row)."""
    from dmpc_codegen.config import load_config

    path = tmp_path / "close.yaml"  # the UAV 1.5 m above the pad: touchdown within 8 s
    path.write_text(Path(_tiny_scenario(tmp_path)).read_text().replace("duration_s: 3.0", "duration_s: 8.0")
                    + "initial:\n  uav: {position: [0.0, 0.0, 1.5], velocity: [0.0, 0.0, 0.0]}\n"
                    "  usv: {position: [0.0, 0.0], velocity: [0.0, 0.0]}\n")
    run = step_times.timed_landing(load_config(path), "distributed", "python", None)
    assert run["landed"]
    assert len(run["uav_cpu"]) == len(run["usv_cpu"]) == len(run["uav"]) > 20
    assert min(run["uav_cpu"]) > 0 and min(run["usv_cpu"]) > 0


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
