"""A minimal Foxglove WebSocket client, for tests and the ``--foxglove`` overhead benchmark:
subscribes to the topics it is given and keeps what arrives. Needs ``websockets`` (a test
extra); a viewer is Foxglove itself."""

from __future__ import annotations

import asyncio
import json
import struct
import threading
import time

MESSAGE_DATA = 0x01
"""Binary opcode of a message: u8 opcode, u32 subscription id, u64 log time (LE), payload."""
SUBPROTOCOL = "foxglove.sdk.v1"
READY_TIMEOUT_S = 30.0
"""Connecting and subscribing take well under a second; this much is for a loaded machine."""


class Probe:
    """A client thread on ``ws://host:port``; ``received[topic]`` = [(log time, payload)]."""

    def __init__(self, port: int, topics: set[str], host: str = "127.0.0.1"):
        self.url, self.topics = f"ws://{host}:{port}", set(topics)
        self.received: dict[str, list[tuple[int, bytes]]] = {t: [] for t in self.topics}
        self.ready, self.error = threading.Event(), None
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, name="foxglove-probe", daemon=True)
        self.thread.start()
        if not self.ready.wait(READY_TIMEOUT_S) or self.error:
            raise RuntimeError(f"probe could not subscribe to {sorted(self.topics)}: {self.error}")

    def _run(self) -> None:
        try:
            asyncio.run(self._client())
        except Exception as exc:
            self.error = exc
            self.ready.set()

    async def _client(self) -> None:
        import websockets

        async with websockets.connect(self.url, subprotocols=[SUBPROTOCOL]) as ws:
            channels: dict[int, str] = {}
            while set(channels.values()) < self.topics:
                message = json.loads(await asyncio.wait_for(ws.recv(), READY_TIMEOUT_S))
                if message.get("op") == "advertise":
                    channels.update({c["id"]: c["topic"] for c in message["channels"]})
            wanted = [c for c, topic in channels.items() if topic in self.topics]
            by_sub = {i: channels[c] for i, c in enumerate(wanted)}
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": i, "channelId": c} for i, c in enumerate(wanted)]}))
            await asyncio.sleep(0.2)  # the server handles the subscription first
            self.ready.set()
            while True:
                try:
                    data = await asyncio.wait_for(ws.recv(), 0.1)
                except asyncio.TimeoutError:
                    if self._stop.is_set():  # drained: nothing arrived for 0.1 s
                        return
                    continue
                except websockets.ConnectionClosed:  # the server stopped
                    return
                if isinstance(data, bytes) and data[0] == MESSAGE_DATA:
                    sub, stamp = struct.unpack_from("<IQ", data, 1)
                    self.received[by_sub[sub]].append((stamp, data[13:]))

    def wait_for(self, counts: dict[str, int], timeout: float = 60.0) -> bool:
        """True once every topic holds at least its count of messages."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if all(len(self.received[t]) >= n for t, n in counts.items()):
                return True
            time.sleep(0.02)
        return False

    def close(self) -> None:
        """Stop once what is already on the socket has been read."""
        self._stop.set()
        self.thread.join(5)
