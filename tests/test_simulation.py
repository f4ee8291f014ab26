"""Closed-loop landings on the paper's scenarios, checked against the safety region."""

import json

import pytest

from dmpc_codegen.config import load_config
from dmpc_codegen.sim.simulator import simulate

from .helpers.cli import run_main as cli
from .helpers.safety import true_margins

NOMINAL = "configs/scenarios/nominal.yaml"
COMM_LOSS = "configs/scenarios/comm_loss.yaml"
REQUIRED_KEYS = {"algorithm", "backend", "horizon", "landed", "landing_time_s",
                 "touchdown_distance_m", "touchdown_vertical_speed_mps",
                 "safety_violation_steps", "min_safety_margin_m", "iteration_ms",
                 "deadline_misses", "messages_sent", "messages_lost"}


@pytest.fixture(scope="module")
def runs():
    cache = {}

    def run(scenario, algorithm):
        if (scenario, algorithm) not in cache:
            cache[scenario, algorithm] = simulate(load_config(scenario), algorithm)
        return cache[scenario, algorithm]
    return run


@pytest.mark.parametrize("algorithm", ["centralized", "distributed", "cascade"])
def test_nominal_landing_is_safe(runs, algorithm):
    result = runs(NOMINAL, algorithm)
    summary = result.summary
    assert set(summary) >= REQUIRED_KEYS
    assert summary["landed"], summary
    assert summary["touchdown_distance_m"] < result.config.safety.d_l
    assert 0 <= summary["touchdown_vertical_speed_mps"] <= 0.3 + 0.05
    assert summary["safety_violation_steps"] == 0
    assert true_margins(result.rows, result.config.safety).min() >= -1e-6
    assert summary["messages_lost"] == 0 and summary["messages_sent"] > 0
    assert summary["qp_failures"] == {"uav": 0, "usv": 0}


@pytest.mark.parametrize("algorithm", ["distributed", "cascade"])
def test_distributed_algorithms_stay_safe_through_the_break(runs, algorithm):
    result = runs(COMM_LOSS, algorithm)
    assert result.summary["messages_lost"] > 0
    down = [r["t"] for r in result.rows if r["link_down"]]
    assert down[0] == pytest.approx(4.0) and down[-1] == pytest.approx(6.45)
    assert result.summary["safety_violation_steps"] == 0
    assert true_margins(result.rows, result.config.safety).min() >= -1e-6
    assert result.summary["landed"]


def test_centralized_under_the_break_is_reported(runs):
    """The paper saw Algorithm 1 violate the region; we report what it does, not force it."""
    comm_loss = runs(COMM_LOSS, "centralized")
    summary = comm_loss.summary
    assert summary["messages_lost"] == 100  # 50 steps × both directions
    assert summary["min_safety_margin_m"] == pytest.approx(true_margins(comm_loss.rows, comm_loss.config.safety).min())


def test_centralized_usv_applies_nothing_without_commands(runs):
    rows = runs(COMM_LOSS, "centralized").rows
    # Inputs sent at 3.95 s still arrive at 4.0 s; from then on until the break ends, none.
    during = [r for r in rows if 4.05 <= r["t"] <= 6.45]
    assert during and all(r["usv_a_x"] == 0 and r["usv_a_y"] == 0 for r in during)
    assert any(r["usv_a_x"] != 0 for r in rows if r["t"] < 4.0)


def test_runs_are_deterministic():
    config = load_config(COMM_LOSS).with_overrides(
        {"comms.loss_probability": 0.2, "duration_s": 3.0})
    a, b = (simulate(config, "distributed").rows for _ in range(2))
    strip = lambda rows: [{k: v for k, v in r.items() if not k.endswith("_ms")} for r in rows]  # noqa: E731
    assert strip(a) == strip(b)


def test_cli_simulate_and_plot(tmp_path):
    scenario = tmp_path / "short.yaml"
    scenario.write_text(f"extends: {__import__('os').path.abspath(NOMINAL)}\nhorizon: 30\n"
                        "outer_horizon: 40\ninner_horizon: 20\n")
    out = tmp_path / "run"
    result = cli("simulate", str(scenario), "--algorithm", "cascade", "--out", str(out))
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) >= REQUIRED_KEYS and summary["algorithm"] == "cascade"
    assert summary["horizon"] == 40 and summary["landed"]
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert {"t", "uav_h", "d", "margin", "w_cmd", "roll", "pitch"} <= set(header)
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == ["altitude_time.png", "altitude_vs_distance.png", "top_view.png",
                    "view_3d.png"]
    for png in out.glob("*.png"):
        png.unlink()
    assert cli("plot", str(out)).returncode == 0
    assert len(list(out.glob("*.png"))) == 4


def test_cli_simulate_bad_input(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("safety: {d_s: 0.5}\n")
    result = cli("simulate", str(bad))
    assert result.returncode == 2 and "safety.d_s: must be greater than" in result.stderr
    assert "Traceback" not in result.stderr
    result = cli("plot", str(tmp_path))
    assert result.returncode == 2 and "not a run directory" in result.stderr


def test_cli_bench_landings_table(tmp_path):
    scenario = tmp_path / "short.yaml"
    scenario.write_text(f"extends: {__import__('os').path.abspath(NOMINAL)}\nhorizon: 30\n")
    result = cli("bench", "landings", "--scenarios", str(scenario), "--algorithms",
                 "distributed,centralized")
    assert result.returncode == 0, result.stderr
    rows = [line for line in result.stdout.splitlines() if line.startswith("| short.yaml")]
    assert [row.split("|")[2].strip() for row in rows] == ["distributed", "centralized"]
    assert all(row.split("|")[3].strip() == "yes" and row.split("|")[7].strip() == "0"
               for row in rows)


def test_stale_plan_guard_in_simulation():
    """At N = 20 (1 s plans) the 2.5 s break outlives the USV plan; the guard keeps it safe."""
    config = load_config(COMM_LOSS).with_overrides({"horizon": 20})
    unguarded = simulate(config, "distributed")
    config = config.with_overrides({"safety.stale_guard_s": 1.0})
    guarded = simulate(config, "distributed")
    assert unguarded.summary["guard_steps"] == 0
    assert unguarded.summary["safety_violation_steps"] > 0  # the phantom boat of a padded plan
    assert guarded.summary["guard_steps"] > 0 and guarded.summary["landed"]
    assert guarded.summary["safety_violation_steps"] == 0 and \
        true_margins(guarded.rows, guarded.config.safety).min() >= -1e-6
    held = [r["uav_h"] for r in guarded.rows if r.get("guard") == 1]
    assert min(held) > 2.0  # it held up high while blind


def test_guard_shorter_than_the_message_period_is_refused(tmp_path):
    from dmpc_codegen.errors import ConfigError

    # 4 steps: enough for the config's algorithm, less than the cascade's c + 1
    config = load_config(NOMINAL).with_overrides({"safety.stale_guard_s": 0.2})
    with pytest.raises(ConfigError, match="safety.stale_guard_s: must cover at least 6 steps"):
        simulate(config, "cascade")
    bad = tmp_path / "g.yaml"
    bad.write_text(f"extends: {__import__('os').path.abspath(NOMINAL)}\nsafety: {{stale_guard_s: 0.05}}\n")
    result = cli("simulate", str(bad), "--out", str(tmp_path / "r"))
    assert result.returncode == 2 and "must cover at least 2 steps" in result.stderr


def test_unwritable_output_is_a_one_line_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = cli("simulate", NOMINAL, "--out", str(blocker / "run"))
    assert result.returncode == 2 and result.stderr.startswith("Error: ")
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr


def test_undelivered_messages_count_as_lost():
    """A delay longer than the run delivers nothing: every message but those of the last
    step (which had no later step to arrive in) is lost."""
    config = load_config(NOMINAL).with_overrides({"duration_s": 2.0, "comms.delay_steps": 1000})
    result = simulate(config, "distributed")
    links = (result.counters["uav_to_usv"], result.counters["usv_to_uav"])
    assert all(link["delivered"] == 0 for link in links)
    steps = result.summary["steps"]
    assert result.summary["messages_sent"] == 2 * steps  # one plan per agent per step
    assert result.summary["messages_lost"] == 2 * (steps - 1)
    delayed = simulate(config.with_overrides({"comms.delay_steps": 2}), "distributed").summary
    assert delayed["messages_lost"] == 2 * 2  # the plans of the two steps before the last
