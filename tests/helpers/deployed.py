"""A deployed pair run to the end on the lock-step clock (:mod:`.lockstep`): both agents'
``AgentRunner`` loops, the handshake and the wire codec over in-memory links that deliver
each step-k frame at step k + 1, as the simulator's links do. Deterministic, and as fast as
the solves."""

from __future__ import annotations

import json

from dmpc_codegen.agents import make_agent
from dmpc_codegen.agents.guard import StaleGuard
from dmpc_codegen.backends import solver_factory
from dmpc_codegen.deploy.runner import AgentRunner, RunOptions
from dmpc_codegen.deploy.transport import FaultInjector, memory_pair
from dmpc_codegen.plants import simulated_vehicle
from dmpc_codegen.roles import ROLES

from .lockstep import LockstepClock


def fly_lockstep(config, algorithm: str, tmp_path, wrap_agent=None, vehicles=None) -> dict:
    """Both agents to the end; {role: (step rows by step, plan records, footer)}.

    ``wrap_agent(role, agent)`` may replace an agent (a faulty one); ``vehicles`` maps a role
    to its vehicle (default: the simulated one)."""
    clock = LockstepClock()
    windows = [(d.start_s, d.duration_s) for d in config.comms.dropouts]
    faults = {role: FaultInjector(config.sample_time, windows) for role in ROLES}
    links = memory_pair(faults, clock, latency_s=config.sample_time / 2)
    solvers = solver_factory("python", config)
    options = RunOptions(start_timeout_s=5.0, silence_timeout_s=5.0)
    runners = []
    for role in ROLES:
        guard = (StaleGuard(config, solvers, algorithm)
                 if role.lands and config.safety.stale_guard_s is not None else None)
        agent = make_agent(role, config, solvers, algorithm)
        if wrap_agent is not None:
            agent = wrap_agent(role, agent)
        vehicle = (vehicles or {}).get(role) or simulated_vehicle(role, config)
        runners.append(AgentRunner(role, config, algorithm, "python", agent, vehicle,
                                   links[role], tmp_path / f"{role}.jsonl", options, guard,
                                   clock=clock, sleep=clock.sleep))
    results = clock.run([runner.run for runner in runners])
    errors = [r for r in results if isinstance(r, BaseException)]
    assert not errors, errors
    logs = {}
    for role in ROLES:
        records = [json.loads(line)
                   for line in (tmp_path / f"{role}.jsonl").read_text().splitlines()]
        rows = {r["step"]: r for r in records if r["type"] == "step"}
        logs[role] = (rows, [r for r in records if r["type"] == "plan"], records[-1])
    return logs
