"""The README's deployment flow end to end on every shipped scenario: both agents fly their
simulated vehicles, then `plot --merge` and `export mcap --merge` review the run.

Short runs (horizon 10, 1.5 s, python backend). Every scenario runs both agents in one
process over in-memory links (the runner's real-time loop, no Zenoh); one runs the real
`scripts/deploy_loopback.sh` with two agent processes over Zenoh to a landing on the
predicted deck, compared with `simulate` (``realtime``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections import deque
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from dmpc_codegen.agents import make_agent
from dmpc_codegen.backends import solver_factory
from dmpc_codegen.cli import main
from dmpc_codegen.config import load_config
from dmpc_codegen.deploy.log import AgentLog
from dmpc_codegen.deploy.runner import AgentRunner, RunOptions
from dmpc_codegen.plants import simulated_vehicle
from dmpc_codegen.sim.simulator import simulate
from dmpc_codegen.world.vehicles import run_sea

from .helpers.memory_transport import MemoryTransport
from .helpers.net import free_port
from .helpers.runners import run_together
from .helpers.scenarios import write_small_scenario
from .helpers.selection import selected_values

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted(p.stem for p in (ROOT / "configs" / "scenarios").glob("*.yaml"))
ROLES = ("uav", "usv")
SHORT = "horizon: 10\nouter_horizon: 10\ninner_horizon: 5\nduration_s: {duration}\n"


def short_scenario(tmp_path: Path, name: str, duration: float = 1.5) -> Path:
    path = tmp_path / f"{name}_short.yaml"
    path.write_text(f"extends: {ROOT}/configs/scenarios/{name}.yaml\n"
                    + SHORT.format(duration=duration))
    return path


def fly_in_memory(config, logs: dict) -> None:
    """Both agents' runners in threads over in-memory links, as the two processes run."""
    solvers = solver_factory("python", config)
    up, down = deque(), deque()
    links = {"uav": MemoryTransport("uav", down, up), "usv": MemoryTransport("usv", up, down)}
    runners = [AgentRunner(role, config, config.algorithm, "python",
                           make_agent(role, config, solvers, config.algorithm, realtime=True),
                           simulated_vehicle(role, config), links[role], logs[role],
                           RunOptions(start_timeout_s=60.0, start_delay_s=0.2))
               for role in ROLES]
    run_together(runners)


def review(logs: dict, out: Path) -> dict:
    """`plot --merge` and `export mcap --merge` as the README runs them; summary.json."""
    cli = CliRunner()
    plotted = cli.invoke(main, ["plot", "--merge", str(logs["uav"]), str(logs["usv"]),
                                "--out", str(out / "run")])
    assert plotted.exit_code == 0, plotted.output
    exported = cli.invoke(main, ["export", "mcap", "--merge", str(logs["uav"]),
                                 str(logs["usv"]), "--out", str(out / "deployed.mcap")])
    assert exported.exit_code == 0, exported.output
    assert (out / "deployed.mcap").stat().st_size > 0
    return json.loads((out / "run" / "summary.json").read_text())


def check_merged_world(config, logs: dict, out: Path, summary: dict) -> None:
    """The merged run has every UAV step and the world's pad where the sea puts it."""
    uav_steps = [r["step"] for r in AgentLog.read(logs["uav"]).rows]
    series = (out / "run" / "timeseries.csv").read_text().splitlines()
    header = series[0].split(",")
    rows = [dict(zip(header, line.split(","))) for line in series[1:]]
    assert [int(float(r["step"])) for r in rows] == uav_steps
    assert summary["world"]["sea"] == config.world.sea.model_dump(mode="json")
    sea, _ = run_sea(config, config.world)
    want = sea.deck(np.array(uav_steps) * config.sample_time).pad_height
    got = np.array([float(r["pad_z"]) for r in rows])
    np.testing.assert_allclose(got, want, atol=1e-6)


def agent_logs(folder: Path) -> dict:
    return {role: folder / "logs" / f"{role}.jsonl" for role in ROLES}


def fly_and_review(name: str, folder: Path) -> dict:
    """One shipped scenario flown and reviewed in ``folder`` (in a pool worker): summary.json."""
    config = load_config(short_scenario(folder, name))
    logs = agent_logs(folder)
    logs["uav"].parent.mkdir()
    fly_in_memory(config, logs)
    return review(logs, folder)


@pytest.fixture(scope="module")
def shipped_runs(request, landing_pool, tmp_path_factory):
    """The selected shipped scenarios flown two at a time on the landing pool:
    {name: (folder, future)}."""
    folders = {name: tmp_path_factory.mktemp(f"deployed_{name}")
               for name in selected_values(request, "name")}
    return {name: (folder, landing_pool.submit(fly_and_review, name, folder))
            for name, folder in folders.items()}


@pytest.mark.slow
@pytest.mark.parametrize("name", SCENARIOS)
def test_deployed_run_of_every_shipped_scenario_merges_plots_and_exports(shipped_runs, name):
    folder, flown = shipped_runs[name]
    summary = flown.result()
    config = load_config(folder / f"{name}_short.yaml")
    check_merged_world(config, agent_logs(folder), folder, summary)


LANDING_STEPS = 5
"""Deployed and simulated landing times may differ by this many steps: the deployed pair is
not deterministic (a step whose solve ends after T_s, e.g. the USV's identification of its
deck model, delays that plan to the peer's next-but-one step)."""
CLOSING_SPEED_MPS = 0.1
"""… and their closing speeds at touchdown by this much (the deck's speed changes by
≈ 0.1 m/s per step at sea state 3)."""


@pytest.mark.realtime
def test_a_deployed_pair_over_zenoh_lands_on_the_predicted_deck_as_simulate_does(tmp_path):
    """README: `scripts/deploy_loopback.sh SCENARIO OUT PORT -- --backend python` — two agent
    processes over Zenoh in sea state 3 (quadrotor, RTK fixes, Kalman filter) with
    ``landing.deck: predicted`` and 30 s of deck history, to a landing."""
    scenario = tmp_path / "deck.yaml"
    write_small_scenario(scenario, "sea_state_3_deck", duration_s=14)
    config = load_config(scenario)
    out = tmp_path / "deployed"
    env = {**os.environ, "DMPC_CODEGEN": f"{sys.executable} -m dmpc_codegen.cli"}
    result = subprocess.run(["bash", str(ROOT / "scripts" / "deploy_loopback.sh"), str(scenario),
                             str(out), str(free_port()), "--", "--backend", "python"],
                            cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Traceback" not in result.stderr
    logs = {role: out / "logs" / f"{role}.jsonl" for role in ROLES}
    summary = json.loads((out / "run" / "summary.json").read_text())
    check_merged_world(config, logs, out, summary)
    check_forecast_travelled(config, AgentLog.read(logs["uav"]).rows)
    simulated = simulate(config, config.algorithm).summary
    assert summary["landed"] and simulated["landed"]
    assert summary["safety_violation_steps"] == simulated["safety_violation_steps"] == 0
    assert abs(summary["landing_time_s"] - simulated["landing_time_s"]) \
        <= LANDING_STEPS * config.sample_time
    assert abs(summary["touchdown_relative_speed_mps"]
               - simulated["touchdown_relative_speed_mps"]) <= CLOSING_SPEED_MPS


def check_forecast_travelled(config, rows: list) -> None:
    """The UAV planned on the USV's forecast from the first message it heard on: the 30 s of
    deck history converged the predictor before step 0 (without it the pad would stay at
    rest, deck_pad_z 0, through the predictor's warm-up); the forecast pad follows the true
    one (RMS error under a quarter of the pad's own spread); the UAV committed on it."""
    heard = next(i for i, r in enumerate(rows) if r["rx"] > 0)
    used = rows[heard:-1]  # the last row is the final state, no command
    assert all(r["deck_pad_z"] != 0.0 for r in used)
    sea, _ = run_sea(config, config.world)
    truth = sea.deck(np.array([r["step"] for r in used]) * config.sample_time).pad_height
    error = np.array([r["deck_pad_z"] for r in used]) - truth
    assert np.sqrt(np.mean(error ** 2)) < 0.25 * np.std(truth)
    assert used[-1]["deck_floor"] == 0.0
