import json
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from dmpc_codegen.config import MAX_HORIZON, Config, config_hash, load_config
from dmpc_codegen.errors import ConfigError

from .helpers.cli import run_main as run_cli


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
    assert c.usv.drag == (0.5, 0.5) and c.usv.max_speed == 3.0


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
    ("safety: {h_z: 1}", "safety.h_z: unknown key; valid keys are: h_s, d_s, d_l, stale_guard_s, "
                         "backoff_m, distance_backoff_m, require_usv_plan, max_wind_mps, "
                         "max_wind_hold_s"),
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


# ── the pydantic schema: immutability, with_overrides, JSON Schema ──────────────────────────

def test_lone_dependent_key_is_checked_against_the_default(tmp_path):
    """Cross-field rules run on defaults too: a lone d_l above the default d_s must fail."""
    with pytest.raises(ConfigError, match=r"safety\.d_s: must be greater than safety\.d_l "
                                          r"\(3\.0\), got 2\.0$"):
        load_config(write(tmp_path, "safety: {d_l: 3.0}\n"))
    with pytest.raises(ConfigError, match=r"^safety\.d_s: must be greater than safety\.d_l"):
        Config().with_overrides({"safety.d_l": 3.0})


def test_config_is_immutable():
    config = load_config("configs/paper.yaml")
    with pytest.raises(ValidationError, match="frozen"):
        config.horizon = 5
    with pytest.raises(ValidationError, match="frozen"):
        config.safety.d_s = 5.0
    assert isinstance(config.uav.drag, tuple) and isinstance(config.comms.dropouts, tuple)
    with pytest.raises(AttributeError):
        config.initial.uav.position.append(1.0)
    assert hash(config) == hash(load_config("configs/paper.yaml"))


def test_with_overrides_sets_keys_and_revalidates():
    base = load_config("configs/scenarios/comm_loss.yaml")
    assert base.comms.dropouts  # the scenario has a break to move
    changed = base.with_overrides({"horizon": 42, "safety.backoff_m": 0.1,
                                   "comms.dropouts[0].start_s": 3.0,
                                   "initial.usv.position": [1.0, 2.0]})
    assert (changed.horizon, changed.safety.backoff_m) == (42, 0.1)
    assert changed.comms.dropouts[0].start_s == 3.0
    assert changed.comms.dropouts[0].duration_s == base.comms.dropouts[0].duration_s
    assert changed.initial.usv.position == (1.0, 2.0)
    assert base.horizon != 42 and base.comms.dropouts[0].start_s != 3.0  # the original stays
    assert changed.with_overrides({}) == changed


@pytest.mark.parametrize("overrides,message", [
    ({"horizon": 1}, "horizon: must be at least 2, got 1"),
    ({"solver.max_iter": 10.5}, "solver.max_iter: must be an integer, got 10.5"),
    ({"comms.dropouts": [{"start_s": 1.0}]},
     "comms.dropouts[0].duration_s: required key is missing"),
    ({"safety.h_z": 1.0}, "safety.h_z: unknown key; valid keys are: h_s, d_s, d_l, "
                          "stale_guard_s, backoff_m, distance_backoff_m, require_usv_plan, "
                          "max_wind_mps, max_wind_hold_s"),
    ({"solvers.rho": 1.0}, "solvers: unknown key; valid keys are: sample_time, algorithm"),
    ({"horizon.n": 1}, "horizon.n: horizon is not a mapping"),
    ({"comms.dropouts[0].start_s": 1.0},
     "comms.dropouts[0].start_s: index [0] out of range (the list has 0 entries)"),
    ({"uav.drag[2]": 1.0}, "uav.drag[2]: index [2] out of range (the list has 2 entries)"),
    ({"uav..drag": 1.0}, "uav..drag: not a key path"),
])
def test_with_overrides_names_the_key(overrides, message):
    with pytest.raises(ConfigError) as info:
        Config().with_overrides(overrides)
    assert str(info.value).startswith(message)


def test_with_overrides_list_element_by_index():
    config = Config().with_overrides({"uav.drag[1]": 0.3, "initial.uav.position[2]": 9.0})
    assert config.uav.drag == (0.1, 0.3) and config.initial.uav.position == (0.0, 0.0, 9.0)
    with pytest.raises(ConfigError, match=r"^uav\.drag\[1\]: must be non-negative, got -0\.3$"):
        Config().with_overrides({"uav.drag[1]": -0.3})


def test_with_overrides_takes_numpy_values():
    config = Config().with_overrides({"seed": np.uint64(2**63), "horizon": np.int64(30),
                                      "initial.usv.position": np.array([1.0, -2.0])})
    assert (config.seed, config.horizon, config.initial.usv.position) == (2**63, 30, (1.0, -2.0))
    assert type(config.seed) is int and type(config.initial.usv.position[0]) is float


def test_config_modules_import_one_way():
    """No import cycle inside the config package, not even through a function-level import:
    the loader and overrides handle plain data, the root model validates it."""
    import ast

    package = Path("dmpc_codegen/config")
    graph = {}
    for path in package.glob("*.py"):
        if path.stem == "__init__":
            continue
        graph[path.stem] = {node.module.split(".")[0] for node in ast.walk(ast.parse(path.read_text()))
                            if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module}
    done, path = set(), []

    def visit(module):
        assert module not in path, f"import cycle: {' -> '.join(path + [module])}"
        if module in done:
            return
        path.append(module)
        for imported in graph.get(module, ()):
            visit(imported)
        path.pop()
        done.add(module)

    for module in graph:
        visit(module)
    assert "loader" in graph and not graph["loader"] and not graph["overrides"]


def test_new_fields_for_backoff_and_relaxation(tmp_path):
    assert (Config().safety.backoff_m, Config().plan_relaxation) == (0.1, 1.0)  # agents: defaults
    assert load_config(write(tmp_path, "plan_relaxation: 0.5\n")).plan_relaxation == 0.5
    for text, message in [("plan_relaxation: 0\n", "plan_relaxation: must be positive, got 0.0"),
                          ("plan_relaxation: 1.5\n", "plan_relaxation: must be in (0, 1], got 1.5"),
                          ("safety: {backoff_m: -0.1}\n",
                           "safety.backoff_m: must be non-negative, got -0.1")]:
        path = write(tmp_path, text)
        with pytest.raises(ConfigError) as info:
            load_config(path)
        assert str(info.value) == f"{path}: {message}"


def _schema_fields(schema: dict):
    for name, model in schema["$defs"].items():
        for key, spec in model["properties"].items():
            yield f"{name}.{key}", spec
    yield from ((f"Config.{key}", spec) for key, spec in schema["properties"].items())


def test_cli_schema_prints_the_json_schema():
    result = run_cli("schema")
    assert result.returncode == 0, result.stderr
    schema = json.loads(result.stdout)
    assert schema["additionalProperties"] is False and "extends" in schema["properties"]
    assert set(schema["properties"]) == {"extends", *Config.model_fields}
    undocumented = [name for name, spec in _schema_fields(schema) if not spec.get("description")]
    assert undocumented == []
    safety = schema["$defs"]["SafetyParams"]["properties"]
    assert safety["d_s"]["default"] == 2.0 and safety["backoff_m"]["minimum"] == 0
    relaxation = schema["properties"]["plan_relaxation"]
    assert (relaxation["exclusiveMinimum"], relaxation["maximum"]) == (0, 1.0)
    drag = schema["$defs"]["UAVParams"]["properties"]["drag"]
    assert (drag["type"], drag["minItems"], drag["maxItems"]) == ("array", 2, 2)


# ── bad input `check` refuses: bounds, YAML 1.2 numbers, duplicate keys, binary files ─────

def assert_refused(tmp_path, text: str, message: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(info.value) == f"{path}: {message}"


@pytest.mark.parametrize("text,message", [
    ("initial: {usv: {position: [1.0e+31, 0.0]}}",
     "initial.usv.position[0]: must be in [-10000, 10000], got 1e+31"),
    ("initial: {uav: {position: [0.0, -2.0e+4, 7.0]}}",
     "initial.uav.position[1]: must be in [-10000, 10000], got -20000.0"),
    ("initial: {uav: {position: [0.0, 0.0, 2.0e+4]}}",
     "initial.uav.position[2]: must be in [-10000, 10000], got 20000.0"),
    ("initial: {uav: {velocity: [0.0, 0.0, -101]}}",
     "initial.uav.velocity[2]: must be in [-100, 100], got -101.0"),
    ("initial: {usv: {velocity: [1.0e+3, 0.0]}}",
     "initial.usv.velocity[0]: must be in [-100, 100], got 1000.0"),
    ("usv: {desired_velocity: [0.0, 500]}",
     "usv.desired_velocity[1]: must be in [-100, 100], got 500.0"),
])
def test_positions_and_velocities_are_bounded(tmp_path, text, message):
    assert_refused(tmp_path, text + "\n", message)


@pytest.mark.parametrize("text,message", [
    ("duration_s: 1.0e+308", "duration_s: must be in (0, 86400], got 1e+308"),
    ("sample_time: 1.0e+300", "sample_time: must be in [0.0001, 10], got 1e+300"),
    ("sample_time: 1.0e-300", "sample_time: must be at least 0.0001, got 1e-300"),
    ("seed: -1", "seed: must be non-negative, got -1"),
    (f"seed: {2**64}", f"seed: must be in [0, {2**64}), got {2**64}"),
    (f"world: {{seed: {2**64}}}", f"world.seed: must be in [0, {2**64}), got {2**64}"),
    ("horizon: 10000000", "horizon: must be in [2, 50000], got 10000000"),
    ("inner_horizon: 60000", "inner_horizon: must be in [2, 50000], got 60000"),
    ("duration_s: 86400", "duration_s: must be at most 200000 sample periods (10000 s at "
                          "sample_time 0.05), got 1728000 steps"),
    ("solver: {max_iter: 100000000}", "solver.max_iter: must be in (0, 10000000], got 100000000"),
    ("cost: {slack_weight: 1.0e+300}", "cost.slack_weight: must be in [0, 1000000000], got 1e+300"),
])
def test_numbers_are_bounded_to_what_the_code_can_honour(tmp_path, text, message):
    assert_refused(tmp_path, text + "\n", message)


def test_large_seeds_and_horizons_at_the_limits_are_accepted(tmp_path):
    config = load_config(write(tmp_path, f"seed: {2**64 - 1}\nhorizon: 20000\n"))
    assert config.seed == 2**64 - 1 and MAX_HORIZON >= 20000  # bench horizon --max-n
    assert config.with_overrides({"world.seed": 2**64 - 1}).world.seed == 2**64 - 1
    assert config.with_overrides({"duration_s": 10000.0}).steps() == 200000


def test_check_refuses_a_huge_horizon_at_once(tmp_path):
    result = run_cli("check", str(write(tmp_path, "horizon: 10000000\n")))
    assert result.returncode == 2 and result.stderr.count("\n") == 1
    assert "horizon: must be in [2, 50000], got 10000000" in result.stderr


def test_landing_tolerance_is_bounded(tmp_path):
    assert_refused(tmp_path, "landing_tolerance_m: 100\n",
                   "landing_tolerance_m: must be in (0, 0.5], got 100.0")
    assert load_config(write(tmp_path, "landing_tolerance_m: 0.5\n")).landing_tolerance_m == 0.5


def test_yaml_1_2_floats_are_numbers(tmp_path):
    config = load_config(write(tmp_path, "duration_s: 1e1\nsample_time: 5E-2\n"
                                         "landing_tolerance_m: 1.0e-1\n"))
    assert (config.duration_s, config.sample_time, config.landing_tolerance_m) == (10.0, 0.05, 0.1)
    # 1.0e7 is read as the number it is: refused for its value, not as a string.
    assert_refused(tmp_path, "duration_s: 1.0e7\n", "duration_s: must be in (0, 86400], "
                                                     "got 10000000.0")
    assert load_config(write(tmp_path, "seed: 7\nhorizon: 12\n")).horizon == 12  # ints stay ints


@pytest.mark.parametrize("text,message", [
    ("duration_s: '1e7'", "duration_s: must be a number: '1e7' is a string; write 1.0e+7"),
    ("uav: {max_speed: \"2.5\"}", "uav.max_speed: must be a number: '2.5' is a string; "
                                  "write 2.5e+0"),
    ("horizon: '100'", "horizon: must be an integer: '100' is a string; write 100"),
    ("uav: {max_speed: fast}", "uav.max_speed: must be a number, got 'fast'"),
])
def test_numeric_looking_strings_say_how_to_write_the_number(tmp_path, text, message):
    assert_refused(tmp_path, text + "\n", message)


@pytest.mark.parametrize("text,key", [("duration_s: 12:30", "duration_s"),
                                      ("seed: 0x10", "seed"), ("horizon: 1_00", "horizon")])
def test_yaml_1_1_number_forms_are_not_read_silently(tmp_path, text, key):
    """Review finding: PyYAML read 12:30 as 750, 0x10 as 16 and 1_00 as 100 without a word."""
    with pytest.raises(ConfigError, match=rf"{key}: "):
        path = tmp_path / "c.yaml"
        path.write_text(text + "\n")
        load_config(path)


def test_duplicate_keys_are_refused_naming_key_and_line(tmp_path):
    assert_refused(tmp_path, "horizon: 10\nseed: 1\nhorizon: 20\n",
                   "line 3: duplicate key 'horizon' (first at line 1)")
    assert_refused(tmp_path, "safety:\n  h_s: 3.0\n  d_s: 2.5\n  h_s: 4.0\n",
                   "line 4: duplicate key 'h_s' (first at line 2)")


def test_binary_config_file_is_a_one_line_error(tmp_path):
    png = tmp_path / "c.yaml"
    png.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    with pytest.raises(ConfigError, match=r"c\.yaml: not a YAML text file \(byte 0 is not "
                                          r"UTF-8\)$"):
        load_config(png)
    nul = tmp_path / "nul.yaml"
    nul.write_bytes(b"horizon: 10\n\x00\x01\x02")
    with pytest.raises(ConfigError, match=r"not a YAML text file \(NUL byte at offset 12\)$"):
        load_config(nul)
    result = run_cli("check", str(png))
    assert result.returncode == 2 and result.stderr.count("\n") == 1
    assert "Traceback" not in result.stderr and "not a YAML text file" in result.stderr


def test_delay_steps_are_bounded(tmp_path):
    assert_refused(tmp_path, "comms: {delay_steps: 1000000000000}\n",
                   "comms.delay_steps: must be in [0, 1000], got 1000000000000")


def test_too_small_stale_guard_is_refused_by_check(tmp_path):
    assert_refused(tmp_path, "safety: {stale_guard_s: 0.05}\n",
                   "safety.stale_guard_s: must cover at least 2 steps (0.1 s: message period + "
                   "delivery) for distributed, got 1 steps")
    assert_refused(tmp_path, "algorithm: cascade\nsafety: {stale_guard_s: 0.2}\n",
                   "safety.stale_guard_s: must cover at least 6 steps (0.3 s: message period + "
                   "delivery) for cascade, got 4 steps")
    assert_refused(tmp_path, "comms: {delay_steps: 3}\nsafety: {stale_guard_s: 0.2}\n",
                   "safety.stale_guard_s: must cover at least 5 steps (0.25 s: message period + "
                   "delivery) for distributed, got 4 steps")
    result = run_cli("check", str(write(tmp_path, "safety: {stale_guard_s: 0.05}\n")))
    assert result.returncode == 2 and "safety.stale_guard_s: must cover at least 2" in result.stderr


@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n", "---\n"])
def test_empty_config_file_is_refused(tmp_path, text):
    assert_refused(tmp_path, text, "the file is empty; write {} (or extends: paper.yaml) to run "
                                   "with the paper's defaults")


def test_explicit_empty_mapping_is_the_paper_defaults(tmp_path):
    assert load_config(write(tmp_path, "{}\n")) == load_config("configs/paper.yaml") == Config()


@pytest.mark.parametrize("text,message", [
    ("outer_horizon: 30\ninner_horizon: 60\n",
     "outer_horizon: must be at least inner_horizon (60), got 30"),
    ("horizon: 40\nouter_horizon: null\n",
     "horizon: must be at least inner_horizon (60) (outer_horizon is null), got 40"),
    ("inner_horizon: 4\n", "inner_horizon: must be at least outer_period (5), got 4"),
])
def test_outer_horizon_below_inner_horizon_is_refused(tmp_path, text, message):
    assert_refused(tmp_path, text, message)


def test_yaml_1_2_booleans_only_true_and_false_on_and_off_are_words(tmp_path):
    from dmpc_codegen.config import load_config

    path = tmp_path / "c.yaml"
    path.write_text("estimation: {disturbance: on}\nsafety: {require_usv_plan: true}\n")
    config = load_config(path)
    assert config.estimation.disturbance == "on" and config.safety.require_usv_plan is True
    path.write_text("safety: {require_usv_plan: yes}\n")
    with pytest.raises(ConfigError, match=r"^.*safety\.require_usv_plan: "):
        load_config(path)


def test_the_qp_config_hash_leaves_out_keys_added_later_only_while_at_their_default():
    """Keys added after solvers were generated (the wind hold, the touchdown window's limits)
    do not change the QPs: at their default the paper keeps the hash it had before they
    existed (f40b0421…, tests/test_later_keys.py), so its generated solver sets still match;
    set, they change it."""
    paper = load_config("configs/paper.yaml")
    assert config_hash(paper) == "f40b0421cf795b6d7668e23eb5abe6fdc4f9f4f137c5e86448ab366f767b3b88"
    later = {"safety": {"max_wind_hold_s": 2.0},
             "landing": {"contact_span_s": 0.25, "max_pad_rise_mps": 0.3,
                         "max_pad_accel_mps2": 0.3, "floor_band_s": 0.5,
                         "go_around_tilt_deg": 8.0, "observe_own_vertical": True,
                         "saturated_descent": True}}
    on = paper.with_overrides({"estimation.disturbance": "on"})  # observe_own_vertical needs it
    for section, keys in later.items():
        for key, value in keys.items():
            assert config_hash(on.with_overrides({f"{section}.{key}": value})) != config_hash(on)
