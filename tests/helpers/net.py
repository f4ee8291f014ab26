"""Loopback ports and Foxglove probes for the tests that talk over sockets."""

import socket
import time

from dmpc_codegen.export.probe import Probe


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(predicate, timeout_s: float = 10.0) -> bool:
    """Poll ``predicate`` until it holds (True) or ``timeout_s`` passes (False)."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def connect(port: int, topics: set[str], timeout: float = 30.0) -> Probe:
    """A probe on the server of a starting process (retried until it listens)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return Probe(port, topics)
        except (RuntimeError, OSError):
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)
