"""A run as it happens, on foxglove-sdk's WebSocket server (Foxglove: *Open connection ▸
Foxglove WebSocket*, ``ws://localhost:8765``): the same channels as an exported MCAP file.

The server and the message building run in their own process: the control loop only puts
each row (and the plans in force) on a queue, so neither a viewer nor the publisher can take
the loop's time (a publisher thread would, by holding the GIL when a step is due).
"""

from __future__ import annotations

import multiprocessing
import signal
import time

from ..config import Config, config_from_dict
from ..errors import DmpcError
from ..plans import PlanRecorder, plans_in_force

DEFAULT_PORT = 8765
START_TIMEOUT_S = 60.0
"""The publisher process imports foxglove-sdk and starts the server within this time."""
LINGER_S = 1.0
"""The server stays up this long after the last row: stopping it at once drops the messages
still queued for a client, so a viewer would miss the run's final state."""


class LiveView:
    """A WebSocket server on ``host:port`` (port 0: any free one) publishing a run's rows."""

    def __init__(self, config: Config, port: int = DEFAULT_PORT, host: str = "127.0.0.1",
                 plans: bool = True, deploy: bool = False):
        self.config = config
        spawn = multiprocessing.get_context("spawn")  # no fork of a process running solvers
        self.queue = spawn.Queue()
        self.status, child_status = spawn.Pipe(duplex=False)
        self.process = spawn.Process(target=_serve, name="foxglove-live", daemon=True,
                                     args=(config.to_dict(), host, port, plans, deploy,
                                           self.queue, child_status))
        self.process.start()
        kind, detail = (self.status.recv() if self.status.poll(START_TIMEOUT_S)
                        else ("error", "the publisher process did not start"))
        if kind == "error":
            self.process.join(5)
            raise DmpcError(f"--foxglove-port: cannot serve on {host}:{port} ({detail})")
        self.port: int = detail

    def submit(self, row: dict, plans: dict | None = None, role: str | None = None) -> None:
        """Queue one row (``role``: a deployed agent's own log row, ``plans`` then holds at
        most its own plan); never blocks."""
        self.queue.put((row, plans, role))

    def close(self) -> None:
        """Publish what is queued, then stop the server and its process."""
        self.queue.put(None)
        self.process.join(START_TIMEOUT_S)
        failure = self._reported_failure()
        if self.process.is_alive():
            self.process.terminate()
            failure = failure or "the publisher process did not stop"
        if failure or self.process.exitcode:
            raise DmpcError(f"foxglove live view: {failure or f'exit {self.process.exitcode}'}")

    def _reported_failure(self) -> str | None:
        try:
            return self.status.recv()[1] if self.status.poll(0) else None
        except EOFError:  # the process ended without a report: it stopped cleanly
            return None


def _serve(config: dict, host: str, port: int, plans: bool, deploy: bool, rows, status) -> None:
    """The publisher process: the server, then every queued row until None."""
    # Ctrl-C reaches the whole process group: the parent stops this process (close()).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import foxglove

    from .channels import RunChannels

    context = foxglove.Context()
    try:
        server = foxglove.start_server(name="dmpc-codegen", host=host, port=port,
                                       context=context)
    except (RuntimeError, OSError) as exc:
        status.send(("error", str(exc)))
        return
    status.send(("ready", server.port))
    try:
        publish_queued(RunChannels(context, config_from_dict(config), plans, deploy), rows)
        time.sleep(LINGER_S)
    except Exception as exc:
        status.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        server.stop()


def publish_queued(channels, rows) -> None:
    """Publish (row, plans, role) items from ``rows`` until None; the static scene first and
    every STATIC_REPEAT_STEPS rows, for viewers that join late."""
    from .channels import STATIC_REPEAT_STEPS

    published = 0
    while (item := rows.get()) is not None:
        row, plans, role = item
        if published % STATIC_REPEAT_STEPS == 0:
            channels.publish_static(int(row["step"]))
        if role is None:
            channels.publish_row(row, plans)
        else:
            channels.publish_agent_row(role, row, (plans or {}).get(role))
        published += 1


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


class AgentFeed:
    """``agent --foxglove``: the deployed runner's observer. Hands each log row of the agent
    and its plan in force (the newest it emitted) to the live view: a queue put, never a
    wait, so the control loop keeps its period."""

    def __init__(self, view: LiveView, role: str):
        self.view, self.role = view, role
        self.points = None

    def __call__(self, row: dict, plan: tuple | None) -> None:
        if plan is not None:
            self.points = plan[1]
        self.view.submit(row, None if self.points is None else {self.role: self.points},
                         self.role)


class LiveRun:
    """``simulate --foxglove``: the live view, the plan recorder it reads, the pacing hook."""

    def __init__(self, config: Config, port: int = DEFAULT_PORT):
        self.view = LiveView(config, port)
        self.plans = PlanRecorder()
        self.feed = RealTimeFeed(self.view, config.sample_time, self.plans.series)

    def close(self) -> None:
        self.view.close()
