"""Assemble one deployed agent: config ──► solvers ──► agent, vehicle, transport ──► runner."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..agents import make_agent
from ..agents.guard import StaleGuard
from ..backends import solver_factory
from ..config import load_config
from .runner import AgentRunner, RunOptions
from .transport import FaultInjector, ZenohTransport, parse_drop_window
from .vehicle import simulated_vehicle

@dataclass
class AgentSpec:
    role: str
    config_path: str
    algorithm: str | None = None
    backend: str = "compiled"
    solver_dir: str = "generated"
    listen: list[str] = field(default_factory=list)
    peers: list[str] = field(default_factory=list)
    log_path: str | None = None
    drop_windows: list[str] = field(default_factory=list)
    loss_probability: float | None = None
    seed: int | None = None
    start_timeout_s: float = 30.0
    silence_timeout_s: float | None = None
    guard_after_steps: int | None = None
    no_guard: bool = False
    prefix: str = "dmpc"


def build_runner(spec: AgentSpec) -> AgentRunner:
    config = load_config(spec.config_path)
    algorithm = spec.algorithm or config.algorithm
    # The scenario's comms section is the default fault injection; the options override it.
    windows = [parse_drop_window(w) for w in spec.drop_windows] if spec.drop_windows else \
        [(d.start_s, d.duration_s) for d in config.comms.dropouts]
    loss = config.comms.loss_probability if spec.loss_probability is None else spec.loss_probability
    seed = config.seed if spec.seed is None else spec.seed
    # Different streams per role, so the two agents' losses are independent.
    faults = FaultInjector(config.sample_time, windows, loss, seed * 2 + (spec.role == "usv"))
    solvers = solver_factory(spec.backend, config, spec.solver_dir)
    agent = make_agent(spec.role, config, solvers, algorithm, realtime=True)
    guard = None
    if spec.role == "uav" and not spec.no_guard:
        guard = StaleGuard(config, solvers, algorithm, spec.guard_after_steps)
    silence = spec.silence_timeout_s
    if silence is None:  # a configured break must not look like a dead UAV
        silence = 5.0 + max((d for _, d in windows), default=0.0)
    options = RunOptions(start_timeout_s=spec.start_timeout_s, silence_timeout_s=silence)
    log_path = spec.log_path or str(Path("runs") / f"agent_{spec.role}.jsonl")
    transport = ZenohTransport(spec.role, spec.listen, spec.peers, faults, spec.prefix)
    meta = {"config_path": spec.config_path, "listen": spec.listen, "peers": spec.peers,
            "drop_windows": windows, "loss_probability": loss,
            "guard_after_steps": guard.after_steps if guard else None}
    try:
        return AgentRunner(spec.role, config, algorithm, spec.backend, agent,
                           simulated_vehicle(spec.role, config), transport, log_path, options,
                           guard, meta=meta)
    except BaseException:
        transport.close()
        raise

