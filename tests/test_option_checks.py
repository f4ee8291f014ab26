"""`agent`, `vehicle-sim` and `bench` refuse a bad option (and a config value they would only
meet late) before they build or run anything: one line naming the flag and the value, exit
status 2; the agent has then made neither a solver, the Zenoh session nor the vehicle."""

from __future__ import annotations

import pytest


from .helpers.cli import Built, agent_refusing_to_build, refuse_to_build, run_main
from .helpers.scenarios import write_small_scenario


@pytest.fixture
def agent(tmp_path, monkeypatch):
    """Runs `agent ROLE --config <N = 20 scenario> ARGS` in this process; building a solver
    factory, a Zenoh transport or a vehicle fails the test."""
    run_agent = agent_refusing_to_build(monkeypatch)
    config = tmp_path / "n20.yaml"
    write_small_scenario(config)

    def run(role: str, *args: str, config_text: str | None = None):
        if config_text is not None:
            write_small_scenario(config, extra=config_text)
        return run_agent(role, "--config", str(config), "--backend", "python", "--log",
                         str(tmp_path / "agent.jsonl"), *args)
    return run


def one_line_error(result) -> str:
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    return lines[0]


LISTEN = ("--listen", "tcp/127.0.0.1:7447")
MAVLINK_UAV = ("--vehicle", "mavlink:udpin:127.0.0.1:14999")


@pytest.mark.parametrize("role, args, error", [
    # Refused only after the solvers were built (the guard's, the key's and the log's checks),
    # the Zenoh endpoints after them, the origin after the transport was opened.
    ("uav", (*LISTEN, "--guard-after", "1"), "--guard-after: must cover at least 2 steps"),
    ("uav", (*LISTEN, "--log", "{tmp}/a_file/uav.jsonl"), "--log: cannot write to"),
    ("uav", (*LISTEN, "--key-file", "{tmp}/short.key"), "--key-file: {tmp}/short.key holds 5 "
                                                        "bytes"),
    ("usv", ("--listen", "tcp/127.0.0.1"), "--listen: expected an endpoint like "
                                           "tcp/127.0.0.1:7447, got 'tcp/127.0.0.1'"),
    ("usv", ("--peer", "udp/host:0"), "--peer: expected an endpoint like tcp/127.0.0.1:7447, "
                                      "got 'udp/host:0'"),
    ("usv", (), "give at least one --listen or --peer endpoint"),
    ("uav", (*LISTEN, *MAVLINK_UAV, "--origin", "91,0,0"),
     "--origin: latitude, longitude or altitude out of range in '91,0,0'"),
    ("uav", (*LISTEN, *MAVLINK_UAV, "--origin", "1,2"),
     "--origin: expected LAT,LON,ALT (degrees, degrees, metres), got '1,2'"),
    # Never checked: a nan deck height would have been every height's offset.
    ("uav", (*LISTEN, *MAVLINK_UAV, "--deck-height", "nan"),
     "--deck-height: must be a finite height in metres, got nan"),
    # Checked before the solvers already; here so that they stay so.
    ("uav", (*LISTEN, "--loss", "nan"), "--loss: must be in [0, 1], got nan"),
    ("uav", (*LISTEN, "--loss", "1.5"), "--loss: must be in [0, 1], got 1.5"),
    ("uav", (*LISTEN, "--drop-window", "3"), "--drop-window: expected START:DURATION in "
                                             "seconds, got '3'"),
    ("uav", (*LISTEN, "--start-timeout", "inf"), "--start-timeout: must be a positive, finite "
                                                 "number of seconds, got inf"),
])
def test_a_bad_agent_option_is_one_line_naming_it_before_anything_is_built(
        agent, tmp_path, role, args, error):
    (tmp_path / "a_file").write_text("")
    (tmp_path / "short.key").write_text("short")
    args = [a.format(tmp=tmp_path) for a in args]
    assert one_line_error(agent(role, *args)).startswith(f"Error: {error.format(tmp=tmp_path)}")


@pytest.mark.parametrize("role, args, got", [
    ("uav", ("--origin", "1,2,3"), "'1,2,3'"),
    ("uav", ("--deck-height", "0.5"), "0.5"),
    ("usv", ("--pad-lever-arm", "0,0,1"), "'0,0,1'"),
    ("usv", ("--autopilot-sysid", "3"), "3"),
    ("uav", ("--baud", "57600"), "57600"),
    ("usv", ("--mavlink-key-file", "k"), "'k'"),
])
def test_a_mavlink_option_with_the_simulated_vehicle_is_refused_not_dropped(agent, role, args,
                                                                            got):
    assert one_line_error(agent(role, *LISTEN, *args)) == (
        f"Error: {args[0]}: only for a MAVLink vehicle (--vehicle mavlink:CONNECTION), this "
        f"{role} agent has --vehicle sim; got {got}")


def test_options_of_the_other_role_are_accepted_as_one_command_line_serves_both(agent):
    for role in ("uav", "usv"):
        with pytest.raises(Built):
            agent(role, *LISTEN, "--guard-after", "20", "--silence-timeout", "3")


def test_a_config_guard_too_short_for_the_chosen_algorithm_is_refused_before_the_build(agent):
    # 0.1 s covers the distributed algorithm's message period, not the cascade's.
    result = agent("uav", *LISTEN, "--algorithm", "cascade",
                   config_text="safety:\n  stale_guard_s: 0.1\n")
    assert one_line_error(result).startswith("Error: safety.stale_guard_s: must cover at least")


def test_good_options_reach_the_build(agent):
    with pytest.raises(Built):
        agent("uav", *LISTEN, "--guard-after", "20", "--loss", "0.1", "--drop-window", "3:1")


def test_vehicle_sim_refuses_a_non_finite_sea_epoch_before_it_opens_the_link(monkeypatch):
    import dmpc_codegen.mavlink.autopilot_sim as autopilot_sim
    monkeypatch.setattr(autopilot_sim, "SimAutopilot", refuse_to_build)
    result = run_main("vehicle-sim", "uav", "--mavlink", "udpout:127.0.0.1:14999",
                      "--sea-epoch", "nan")
    assert one_line_error(result) == "Error: --sea-epoch: must be a finite Unix time in " \
                                     "seconds, got nan"


@pytest.mark.parametrize("args, target", [
    (["zenoh", "--period", "nan"], "dmpc_codegen.deploy.latency.loopback"),
    (["horizon", "--rate", "inf"], "dmpc_codegen.bench.horizon.run_benchmark"),
    (["horizon", "--tolerance", "nan"], "dmpc_codegen.bench.horizon.run_benchmark"),
    (["deck-prediction", "--every", "nan"], "dmpc_codegen.bench.deck_prediction.sea_state_errors"),
])
def test_bench_refuses_a_non_finite_number_naming_the_flag(monkeypatch, args, target):
    monkeypatch.setattr(target, refuse_to_build)
    result = run_main("bench", *args)
    assert result.returncode == 2, result.stderr
    assert f"Invalid value for '{args[1]}': {args[2]!r} is not a finite number" in result.stderr


def test_bench_landings_loads_every_scenario_before_the_first_landing(monkeypatch):
    monkeypatch.setattr("dmpc_codegen.bench.landings.landing_rows", refuse_to_build)
    result = run_main("bench", "landings", "--config",
                                       "configs/scenarios/nominal.yaml", "--config", "nope.yaml")
    assert one_line_error(result) == "Error: nope.yaml: no such file"


def test_bench_qp_refuses_an_unknown_problem_before_the_first_solve(monkeypatch):
    monkeypatch.setattr("dmpc_codegen.cli.bench.scaling_table", refuse_to_build)
    result = run_main("bench", "qp", "--problems", "vertical,vertcal")
    assert one_line_error(result).startswith("Error: --problems: unknown problem name 'vertcal' in 'vertical,vertcal'")


@pytest.mark.parametrize("command, target", [
    ("qp", "dmpc_codegen.cli.bench.scaling_table"),
    ("bandwidth", "dmpc_codegen.bench.bandwidth.bandwidth_rows")])
def test_bench_names_its_own_problems_flag_in_a_problem_error(monkeypatch, command, target):
    monkeypatch.setattr(target, refuse_to_build)
    for value, error in (("vertcal", "unknown problem name 'vertcal'"), (",", "no problem names")):
        result = run_main("bench", command, "--problems", value)
        assert one_line_error(result).startswith(f"Error: --problems: {error}")


def test_bench_bandwidth_reads_the_horizon_run_before_the_timing(monkeypatch, tmp_path):
    monkeypatch.setattr("dmpc_codegen.bench.bandwidth.bandwidth_rows", refuse_to_build)
    result = run_main("bench", "bandwidth", "--horizon-run", str(tmp_path))
    assert one_line_error(result).startswith(
        f"Error: --horizon-run: cannot read {tmp_path / 'horizon.json'} (a `bench horizon` run's "
        "folder?)")
    (tmp_path / "horizon.json").write_text("{}")
    result = run_main("bench", "bandwidth", "--horizon-run", str(tmp_path))
    assert one_line_error(result) == (f"Error: --horizon-run: {tmp_path} is not a `bench horizon "
                                      "--backend compiled` run (needs horizon.json and generated/)")
