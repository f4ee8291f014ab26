"""The in-memory transport of the tests: the deployed one, with the data frames sent at some
steps lost (counted as the fault injector would)."""

from __future__ import annotations

from collections import deque

from dmpc_codegen.deploy.transport import MemoryTransport as _MemoryTransport


class MemoryTransport(_MemoryTransport):
    def __init__(self, role: str, inbox: deque, outbox: deque, drop_steps=()):
        super().__init__(role, inbox, outbox)
        self.drop_steps = set(drop_steps)

    def send(self, data: bytes, step) -> bool:
        if step in self.drop_steps:
            self.counters.sent += 1
            self.counters.lost += 1
            return False
        return super().send(data, step)
