"""An in-memory stand-in for the Zenoh transport: what the deployed runner needs of it."""

from __future__ import annotations

import time
from collections import deque

from dmpc_codegen.deploy.transport import TransportCounters

ROLES = ("uav", "usv")


class MemoryTransport:
    """One agent's end of an in-memory transport; data frames sent at a step in ``drop_steps`` are
    lost (counted as the fault injector would)."""

    def __init__(self, role: str, inbox: deque, outbox: deque, drop_steps=()):
        self.role, self.peer = role, ROLES[1 - ROLES.index(role)]
        self.inbox, self.outbox, self.drop_steps = inbox, outbox, set(drop_steps)
        self.counters, self.faults = TransportCounters(), None

    def send(self, data: bytes, step) -> bool:
        self.counters.sent += 1
        if step in self.drop_steps:
            self.counters.lost += 1
            return False
        self.send_control(data)
        return True

    def send_control(self, data: bytes) -> None:
        self.outbox.append((time.time(), data))

    def receive(self) -> list:
        items = []
        while self.inbox:
            items.append(self.inbox.popleft())
        return items

    def close(self) -> None:
        pass
