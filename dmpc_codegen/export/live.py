"""A run as it happens, on foxglove-sdk's WebSocket server (Foxglove: *Open connection ▸
Foxglove WebSocket*, ``ws://localhost:8765``): the same channels as an exported MCAP file.

The control loop only hands each row (and the plans in force) to a queue; a worker thread
builds and sends the messages, so a slow or absent viewer never delays a step.
"""

from __future__ import annotations

import queue
import threading
import time

import foxglove

from ..config import Config
from ..errors import DmpcError
from .channels import STATIC_REPEAT_STEPS, RunChannels
from ..plans import PlanRecorder, plans_in_force

DEFAULT_PORT = 8765
_STOP = object()


class LiveView:
    """A WebSocket server on ``host:port`` (port 0: any free one) publishing a run's rows."""

    def __init__(self, config: Config, port: int = DEFAULT_PORT, host: str = "127.0.0.1",
                 plans: bool = True, deploy: bool = False):
        self.context = foxglove.Context()
        try:
            self.server = foxglove.start_server(name="dmpc-codegen", host=host, port=port,
                                                context=self.context)
        except (RuntimeError, OSError) as exc:
            raise DmpcError(f"--foxglove-port: cannot serve on {host}:{port} ({exc})") from None
        self.channels = RunChannels(self.context, config, plans=plans, deploy=deploy)
        self.queue: queue.SimpleQueue = queue.SimpleQueue()
        self.error: BaseException | None = None
        self.worker = threading.Thread(target=self._publish, name="foxglove-live", daemon=True)
        self.worker.start()

    @property
    def port(self) -> int:
        return self.server.port

    def submit(self, row: dict, plans: dict | None = None, role: str | None = None) -> None:
        """Queue one row (``role``: a deployed agent's own log row); never blocks."""
        self.queue.put((row, plans, role))

    def _publish(self) -> None:
        try:
            self._publish_queued()
        except BaseException as exc:  # noqa: BLE001 (re-raised by close(), in the caller)
            self.error = exc

    def _publish_queued(self) -> None:
        published = 0
        while (item := self.queue.get()) is not _STOP:
            row, plans, role = item
            if role is not None:
                self.channels.publish_deploy(role, row)
                continue
            if published % STATIC_REPEAT_STEPS == 0:  # late joiners get the scene too
                self.channels.publish_static(int(row["step"]))
            self.channels.publish_row(row, plans)
            published += 1

    def close(self) -> None:
        """Send what is queued, then stop the server."""
        self.queue.put(_STOP)
        self.worker.join()
        self.server.stop()
        if self.error is not None:
            raise self.error


class RealTimeFeed:
    """The simulator's per-step hook for ``--foxglove``: hands the row (and the plans in force)
    to the live view, then sleeps until the next step is due on the wall clock (real-time
    pacing from the end of the first step, after the solvers are built; a step that overran
    is caught up by not sleeping). Never ends the run.

    ``plans``: {role: PlanSeries} that the run's recorder fills as it goes.
    """

    def __init__(self, view: LiveView, sample_time: float, plans: dict | None = None,
                 clock=time.monotonic, sleep=time.sleep):
        self.view, self.sample_time, self.plans = view, sample_time, plans
        self.clock, self.sleep = clock, sleep
        self.start: float | None = None
        """Wall-clock time at which step 0 was due."""
        self.last_step = -1

    def __call__(self, row: dict) -> bool:
        k = self.last_step = int(row["step"])
        if self.start is None:
            self.start = self.clock() - k * self.sample_time
        self.view.submit(row, plans_in_force(self.plans, k))
        remaining = self.start + (k + 1) * self.sample_time - self.clock()
        if remaining > 0:
            self.sleep(remaining)
        return False

    def finish(self, rows: list[dict]) -> None:
        """Hand over the rows the hook did not see (the touchdown step, the final state)."""
        for row in rows:
            if int(row["step"]) > self.last_step:
                self.view.submit(row, plans_in_force(self.plans, int(row["step"])))


class LiveRun:
    """``simulate --foxglove``: the live view, the plan recorder it reads, the pacing hook."""

    def __init__(self, config: Config, port: int = DEFAULT_PORT):
        self.view = LiveView(config, port)
        self.plans = PlanRecorder()
        self.feed = RealTimeFeed(self.view, config.sample_time, self.plans.series)

    def close(self) -> None:
        self.view.close()
