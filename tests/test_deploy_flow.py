"""The README's deployment flow end to end on every shipped scenario: both agents fly their
simulated vehicles, then `plot --merge` and `export mcap --merge` review the run.

Short runs (horizon 10, 1.5 s, python backend). Every scenario runs both agents in one
process over in-memory links (the runner's real-time loop, no Zenoh); one runs the real
`scripts/deploy_loopback.sh` with two agent processes over Zenoh (``realtime``).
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
from dmpc_codegen.world.vehicles import run_sea

from .helpers.memory_transport import MemoryTransport
from .helpers.net import free_port
from .helpers.runners import run_together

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


@pytest.mark.slow
@pytest.mark.parametrize("name", SCENARIOS)
def test_deployed_run_of_every_shipped_scenario_merges_plots_and_exports(tmp_path, name):
    config = load_config(short_scenario(tmp_path, name))
    logs = {role: tmp_path / "logs" / f"{role}.jsonl" for role in ROLES}
    logs["uav"].parent.mkdir()
    fly_in_memory(config, logs)
    summary = review(logs, tmp_path)
    check_merged_world(config, logs, tmp_path, summary)


@pytest.mark.realtime
def test_the_loopback_script_deploys_and_reviews_a_filtered_wavy_world(tmp_path):
    """README: `scripts/deploy_loopback.sh SCENARIO OUT PORT -- --backend python`, then
    `export mcap --merge` — on sea state 3 (quadrotor, RTK fixes, Kalman filter)."""
    scenario = short_scenario(tmp_path, "sea_state_3", duration=2.0)
    out = tmp_path / "deployed"
    env = {**os.environ, "DMPC_CODEGEN": f"{sys.executable} -m dmpc_codegen.cli"}
    result = subprocess.run(["bash", str(ROOT / "scripts" / "deploy_loopback.sh"), str(scenario),
                             str(out), str(free_port()), "--", "--backend", "python"],
                            cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Traceback" not in result.stderr
    logs = {role: out / "logs" / f"{role}.jsonl" for role in ROLES}
    exported = subprocess.run([sys.executable, "-m", "dmpc_codegen.cli", "export", "mcap",
                               "--merge", str(logs["uav"]), str(logs["usv"]), "--out",
                               str(out / "deployed.mcap")], cwd=ROOT, capture_output=True,
                              text=True, timeout=300)
    assert exported.returncode == 0, exported.stderr
    summary = json.loads((out / "run" / "summary.json").read_text())
    check_merged_world(load_config(scenario), logs, out, summary)
