"""Two deployed agents in one process over in-memory links: the start states the vehicles
report in the handshake, and the hold when a solve fails with no plan left.

The runners' loops run in real time, but nothing asserted depends on timing: step 0 always
runs, the hold comes at the first step whose plan is used up (later, never earlier, when a
slow machine skips steps), and every wait is on a thread finishing with a generous timeout.
"""

from __future__ import annotations

import json
import threading
from collections import deque
from dataclasses import dataclass

import numpy as np
import pytest

from dmpc_codegen.agents import make_agent
from dmpc_codegen.agents.planner import Planner
from dmpc_codegen.backends import solver_factory
from dmpc_codegen.deploy.runner import AgentRunner, RunOptions
from dmpc_codegen.plants import SimulatedVehicle, simulated_uav, simulated_usv
from dmpc_codegen.plants import UAVPlant, USVPlant
from dmpc_codegen.plants.usv import USVState
from dmpc_codegen.record.columns import UAV_COMMAND_NAMES

from .helpers.forced_failure import CONFIG, N, FailingAfter
from .helpers.memory_transport import MemoryTransport

@dataclass
class Run:
    logs: dict
    vehicles: dict
    footers: dict

    def records(self, role: str, kind: str) -> list[dict]:
        rows = [json.loads(line) for line in self.logs[role].read_text().splitlines()]
        return [r for r in rows if r["type"] == kind]


def run_pair(tmp_path, vehicles: dict, solvers: dict | None = None) -> Run:
    """Both agents (distributed) to the end of the run, each in its own thread. The USV's
    step-0 plan is lost, so the UAV's step 0 surely ran on the handshake's start state (an
    in-memory link could otherwise deliver it within the same tick)."""
    up, down = deque(), deque()
    links = {"uav": MemoryTransport("uav", up, down),
             "usv": MemoryTransport("usv", down, up, drop_steps={0})}
    options = RunOptions(start_timeout_s=60.0, start_delay_s=1.0, silence_timeout_s=10.0,
                         live_start_states=True)
    runners, footers, errors = {}, {}, []
    for role in ("uav", "usv"):
        factory = (solvers or {}).get(role) or solver_factory("python", CONFIG)
        agent = make_agent(role, CONFIG, factory, "distributed", realtime=True)
        runners[role] = AgentRunner(role, CONFIG, "distributed", "python", agent,
                                    vehicles[role], links[role], tmp_path / f"{role}.jsonl",
                                    options)

    def run(role):
        try:
            footers[role] = runners[role].run()
        except BaseException as exc:  # reported below, with the role
            errors.append((role, exc))

    threads = [threading.Thread(target=run, args=(role,)) for role in runners]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(120)
    assert not errors, errors
    assert set(footers) == {"uav", "usv"}, "an agent did not finish within 120 s"
    return Run({role: tmp_path / f"{role}.jsonl" for role in runners}, vehicles, footers)


class RecordingVehicle(SimulatedVehicle):
    """A simulated vehicle that records the order of the runner's start-up calls."""

    def __init__(self, vehicle: SimulatedVehicle):
        self.__dict__.update(vehicle.__dict__)
        self.calls: list[str] = []

    def standby(self) -> None:
        self.calls.append("standby")

    def start_state(self):
        self.calls.append("start_state")
        return super().start_state()

    def apply(self, step, command) -> None:
        if not self.calls or self.calls[-1] != "apply":
            self.calls.append("apply")
        super().apply(step, command)


def first_uav_command(x_b: np.ndarray) -> np.ndarray:
    """The UAV agent's step-0 command, computed apart from any runner, against x_b."""
    agent = make_agent("uav", CONFIG, solver_factory("python", CONFIG), "distributed")
    agent.assume_other_state(x_b)
    return agent.step(0, UAVPlant(CONFIG).measure(), []).command


def test_the_uav_plans_its_first_step_against_where_the_usv_really_starts(tmp_path):
    # The USV's vehicle is not where initial.* says: 3 m east, 2 m south, already moving.
    x_b = CONFIG.initial.x_b() + np.array([3.0, -2.0, 0.4, 0.0])
    usv = RecordingVehicle(simulated_usv(CONFIG, USVPlant(CONFIG, USVState(x_b))))
    run = run_pair(tmp_path, {"uav": simulated_uav(CONFIG), "usv": usv})
    uav_header, usv_header = run.records("uav", "header")[0], run.records("usv", "header")[0]
    assert uav_header["peer_start_state"] == x_b.tolist()
    assert usv_header["peer_start_state"] == CONFIG.initial.x_h().tolist()
    step0 = run.records("uav", "step")[0]
    assert step0["step"] == 0 and step0["rx"] == 0
    logged = np.array([step0[name] for name in UAV_COMMAND_NAMES[:3]])
    # The same command as an agent that assumes the real USV state, computed here ...
    assert logged == pytest.approx(first_uav_command(x_b), abs=1e-9)
    # ... and not the one assuming initial.* (which the agent did before wire v3).
    assert not np.allclose(logged, first_uav_command(CONFIG.initial.x_b()), atol=1e-3)
    # The USV's vehicle was kept in standby with each HELLO and after the START (it starts
    # the start delay later), up to its first command.
    first_apply = usv.calls.index("apply")
    assert usv.calls[first_apply - 1] == "standby" and "start_state" in usv.calls[:first_apply]


def test_a_failed_solve_with_no_plan_left_holds_the_vehicle_logs_and_counts_it(tmp_path):
    good = 5
    python = solver_factory("python", CONFIG)
    failing = {"usv": lambda problem, horizon: FailingAfter(python(problem, horizon), good)}
    usv = simulated_usv(CONFIG)
    run = run_pair(tmp_path, {"uav": simulated_uav(CONFIG), "usv": usv}, failing)
    events = [e for e in run.records("usv", "event") if e["event"] == "no_plan_hold"]
    assert len(events) == 1, events
    hold_step = events[0]["step"]
    # Steps 0..good-1 solved; the plan of step good-1 covers N inputs, so the first step
    # without one is good-1+N (later only if the loop skipped steps).
    assert hold_step >= good - 1 + N
    rows = {r["step"]: r for r in run.records("usv", "step")}
    assert rows[hold_step].get("no_plan") == 1
    assert not any(r.get("no_plan") for k, r in rows.items() if k < hold_step)
    footer = run.footers["usv"]
    assert footer["stop_reason"] == "no_plan_hold" and footer["no_plan_holds"] == 1
    assert footer["agent"]["qp_failures"] >= 1
    assert footer["vehicle"] == {"holds": 1}
    assert usv.held.startswith(f"solve failed at step {hold_step}")
    # The hold brakes the boat (a = −k v) instead of applying the fallback command.
    assert max(rows) > hold_step  # the final state row: the agent stopped at the next step
    v_at_hold = np.hypot(rows[hold_step]["usv_vx"], rows[hold_step]["usv_vy"])
    usv.read_state(usv.step + 20)  # one more second of holding
    assert np.hypot(*usv.true_state().x_b[2:4]) < 0.5 * v_at_hold
    # The UAV was told (BYE stopped) and finished its run; it never held.
    assert run.footers["uav"]["no_plan_holds"] == 0


def test_a_planner_has_no_plan_left_n_steps_after_its_last_good_solve():
    python = solver_factory("python", CONFIG)
    planner = Planner(FailingAfter(python("distributed_usv", N), 1))
    theta = {"x0": CONFIG.initial.x_b(), "x_other": np.tile(CONFIG.initial.x_h(), (N + 1, 1)),
             "v_des": np.zeros(2)}
    planner.solve(3, **theta)
    assert not planner.exhausted
    for step in range(4, 3 + N):  # the plan of step 3 has inputs for steps 3 … 3 + N − 1
        planner.solve(step, **theta)
        assert not planner.exhausted, step
    planner.solve(3 + N, **theta)
    assert planner.exhausted and planner.failures == N
    never = Planner(FailingAfter(python("distributed_usv", N), 0))
    never.solve(0, **theta)
    assert never.exhausted  # no good plan at all
