"""The project's simulated autopilot (SimAutopilot) in a thread, for the MAVLink bridge tests."""

from __future__ import annotations

import threading

from dmpc_codegen.config import load_config
from dmpc_codegen.mavlink.autopilot_sim import SimAutopilot

CONFIG = load_config("configs/scenarios/nominal.yaml")


class Autopilot:
    """A SimAutopilot running in a thread for the duration of a test."""

    def __init__(self, role: str, port: int, **options):
        self.sim = SimAutopilot(role, CONFIG, f"udpout:127.0.0.1:{port}", **options)
        self.done = threading.Event()
        self.thread = threading.Thread(target=self.sim.run, args=(60.0, self.done.is_set),
                                       daemon=True)

    def __enter__(self) -> SimAutopilot:
        self.thread.start()
        return self.sim

    def __exit__(self, *exc) -> None:
        self.done.set()
        self.thread.join(5)
        self.sim.close()
