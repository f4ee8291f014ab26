"""bench replay: a problem's recorded solves through solver variants, side by side."""

import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from dmpc_codegen.bench.problem_replay import parse_variant, record, replay, split_entry
from dmpc_codegen.cli import main
from dmpc_codegen.errors import ConfigError


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "tiny.yaml"
    path.write_text(f"extends: {Path('configs/scenarios/nominal.yaml').resolve()}\nhorizon: 12\n")
    return str(path)


def test_parse_variant_reads_yaml_values_and_refuses_a_bare_key():
    assert parse_variant("tight:eps_abs=1.0e-5,relax_initial_rows=true") == (
        "tight", {"eps_abs": 1e-5, "relax_initial_rows": True})
    assert parse_variant("default:") == ("default", {})
    with pytest.raises(ConfigError, match="expected key=value"):
        parse_variant("x:rho")


def test_replay_solves_every_recorded_theta_with_each_variant(tiny):
    sequence = record(tiny, "distributed", "vertical", 0)
    solves = sum(kind == "solve" for kind, _ in sequence.events)
    runs = replay(sequence, "vertical", [("default", {}), ("capped", {"max_iter": 5}),
                                         ("piqp", {"backend": "piqp"})])
    assert solves > 100 and all(len(r["iterations"]) == solves for r in runs.values())
    assert max(runs["capped"]["iterations"]) == 5 and runs["capped"]["failed"] > 0
    assert runs["default"]["failed"] == 0 and max(runs["piqp"]["u0_error"]) < 1e-4


def test_bench_replay_prints_a_row_per_variant_and_refuses_a_bad_key(tiny):
    args = ["bench", "replay", "--config", tiny, "--seeds", "1", "--algorithm", "distributed"]
    result = CliRunner().invoke(main, args + ["--variant", "default:", "--variant", "rho 1:rho=1.0"])
    assert result.exit_code == 0, result.output
    rows = [line.split(" | ")[:2] for line in result.stdout.splitlines() if line.startswith("| ")]
    assert rows[1:] == [["| tiny", "default"], ["| tiny", "rho 1"]]
    assert "| 1.00 / 1.00 |" in result.stdout.splitlines()[2]
    bad = CliRunner().invoke(main, args + ["--variant", "x:rho=-1"])
    assert bad.exit_code == 2 and "solver.problems.vertical.rho" in bad.output


def test_a_precision_variant_needs_the_compiled_backend_and_a_known_precision():
    assert split_entry("f", {"precision": "float", "rho": 1.0}) == (
        {"rho": 1.0, "backend": "compiled"}, "float")
    assert split_entry("d", {"rho": 1.0}) == ({"rho": 1.0}, None)
    with pytest.raises(ConfigError, match="precision must be double or float, got 'half'"):
        split_entry("h", {"precision": "half"})
    with pytest.raises(ConfigError, match="precision needs the compiled backend, got "
                                          "backend='piqp'"):
        split_entry("p", {"precision": "float", "backend": "piqp"})


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("cmake") is None, reason="needs CMake")
def test_replay_runs_generated_double_and_float_solvers_beside_python(tiny, tmp_path):
    sequence = record(tiny, "distributed", "vertical", 0)
    runs = replay(sequence, "vertical", [("python", {}), ("double", {"precision": "double"}),
                                         ("float", {"precision": "float"})], tmp_path)
    # The double C solver runs the interpreted solver's algorithm step for step.
    assert runs["double"]["iterations"] == runs["python"]["iterations"]
    assert max(runs["double"]["u0_diff"]) < 1e-9 and runs["python"]["u0_diff"] == [0.0] * len(
        runs["python"]["u0_diff"])
    assert runs["float"]["failed"] == 0
    (manifest,) = (tmp_path / "float").glob("*/vertical_N12/manifest.json")
    assert json.loads(manifest.read_text())["precision"] == "float"

