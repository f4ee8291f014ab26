"""bench bandwidth: generated double and float solvers per ADMM iteration, and the bound."""

import json
import shutil

import pytest
from click.testing import CliRunner

from dmpc_codegen.cli import main


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("cmake") is None, reason="needs CMake")
def test_bench_bandwidth_bounds_a_compiled_horizon_run_by_its_uav_problems(tmp_path):
    run = tmp_path / "horizon"
    horizon = CliRunner().invoke(main, ["bench", "horizon", "--quick", "--algorithms",
                                        "distributed", "--backend", "compiled", "--warm-start",
                                        "shifted", "--baseline", "none", "--out", str(run),
                                        # the cap at once: one N compiled (and Fig. 5's), not 8 and 16
                                        "--start", "distributed=16"])
    assert horizon.exit_code == 0, horizon.output
    result = CliRunner().invoke(main, ["bench", "bandwidth", "--problems", "vertical",
                                       "--horizons", "8", "--solves", "2", "--solver-dir",
                                       str(tmp_path / "bw"), "--horizon-run", str(run)])
    assert result.exit_code == 0, result.output
    rows = [line.split(" | ") for line in result.stdout.splitlines() if line.startswith("| ")]
    assert [r[2] for r in rows[1:3]] == ["double", "float"]
    (bound,) = [r for r in rows if r[0] == "| distributed sparse+shift"]
    at_max = json.loads((run / "horizon.json").read_text())["results"][0]["at_max"]
    assert bound[1] == str(at_max["N"]) and bound[4] == f"{at_max['uav_ms']['mean']:.1f}"
    assert "distributed_uav (" in bound[2] and "vertical (" in bound[2]
    assert "distributed_usv" not in bound[2]  # the USV's solver is not on the UAV's step
