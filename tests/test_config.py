import subprocess
import sys
from pathlib import Path

import pytest

from dmpc_codegen.config import Config, config_hash, load_config
from dmpc_codegen.errors import ConfigError


def write(tmp_path: Path, text: str, name: str = "c.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_paper_file_equals_defaults():
    assert load_config("configs/paper.yaml") == Config()


def test_paper_values():
    c = load_config("configs/paper.yaml")
    assert c.sample_time == 0.05
    assert (c.safety.h_s, c.safety.d_s, c.safety.d_l) == (4.0, 2.0, 1.0)
    assert c.uav.vertical.tau_w == 0.4 and c.uav.vertical.w_min_land == -0.3
    assert c.usv.drag == [0.5, 0.5] and c.usv.max_speed == 3.0


def test_extends_overrides_key_by_key(tmp_path):
    base = Path("configs/paper.yaml").resolve()
    sub = tmp_path / "sub"
    sub.mkdir()
    write(tmp_path, f"extends: {base}\nsafety: {{h_s: 3.0}}\n", "mid.yaml")
    path = write(sub, "extends: ../mid.yaml\nhorizon: 42\nsafety: {d_s: 2.5}\n")
    c = load_config(path)
    assert (c.horizon, c.safety.h_s, c.safety.d_s, c.safety.d_l) == (42, 3.0, 2.5, 1.0)
    assert c.uav.max_speed == 5.0


@pytest.mark.parametrize("text,message", [
    ("safety: {d_s: 0.5}", "safety.d_s: must be greater than safety.d_l (1.0), got 0.5"),
    ("safety: {h_s: 0}", "safety.h_s: must be positive, got 0.0"),
    ("sample_time: -0.05", "sample_time: must be positive, got -0.05"),
    ("horizon: 1", "horizon: must be at least 2, got 1"),
    ("horizon: 10.5", "horizon: must be an integer, got 10.5"),
    ("uav: {max_speed: fast}", "uav.max_speed: must be a number, got 'fast'"),
    ("uav: {vertical: {speed_bounds: [1.0, -1.0]}}",
     "uav.vertical.speed_bounds: lower bound 1.0 is greater than upper bound -1.0"),
    ("uav: {drag: [0.1]}", "uav.drag: must have 2 entries, got 1"),
    ("algorithm: greedy", "algorithm: must be one of centralized, distributed, cascade, got 'greedy'"),
    ("safety: {h_z: 1}", "safety.h_z: unknown key; valid keys are: h_s, d_s, d_l, stale_guard_s"),
    ("comms: {loss_probability: 1.5}", "comms.loss_probability: must be in [0, 1], got 1.5"),
    ("comms: {dropouts: [{start_s: 4.0}]}", "comms.dropouts[0].duration_s: required key is missing"),
    ("safety: [1, 2]", "safety: must be a mapping, got [1, 2]"),
])
def test_bad_values_name_the_key(tmp_path, text, message):
    path = write(tmp_path, text + "\n")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(info.value) == f"{path}: {message}"


def test_yaml_syntax_error_has_line(tmp_path):
    path = write(tmp_path, "horizon: 10\nsafety:\n  h_s: [1\n")
    with pytest.raises(ConfigError, match=r"YAML syntax error at line \d+"):
        load_config(path)


def test_missing_file_and_cycle(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_config(tmp_path / "nope.yaml")
    write(tmp_path, "extends: b.yaml\n", "a.yaml")
    write(tmp_path, "extends: a.yaml\n", "b.yaml")
    with pytest.raises(ConfigError, match="extends: cycle"):
        load_config(tmp_path / "a.yaml")


def test_hash_ignores_scenario_but_not_problem(tmp_path):
    base = config_hash(load_config(write(tmp_path, "seed: 1\n", "a.yaml")))
    assert base == config_hash(load_config(write(tmp_path, "seed: 2\nduration_s: 5\n", "b.yaml")))
    assert base != config_hash(load_config(write(tmp_path, "safety: {h_s: 3}\n", "c.yaml")))


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "dmpc_codegen.cli", *args],
                          capture_output=True, text=True)


def test_cli_check_ok():
    result = run_cli("check", "configs/paper.yaml")
    assert result.returncode == 0, result.stderr
    assert "vertical" in result.stdout and "d_s: 2.0" in result.stdout
    row = next(line for line in result.stdout.splitlines() if line.startswith("distributed_uav"))
    assert row.split()[1:4] == ["100", "808", "1212"]


@pytest.mark.parametrize("text,fragment", [
    ("safety: {d_s: 0.5}\n", "safety.d_s: must be greater than"),
    ("bogus: 1\n", "bogus: unknown key; valid keys are: sample_time"),
])
def test_cli_check_bad_input_one_line_exit_2(tmp_path, text, fragment):
    result = run_cli("check", str(write(tmp_path, text)))
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and fragment in result.stderr
    assert "Traceback" not in result.stderr


def test_cli_check_missing_file():
    result = run_cli("check", "does/not/exist.yaml")
    assert result.returncode == 2 and "no such file" in result.stderr
