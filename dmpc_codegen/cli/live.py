"""The Foxglove options of ``simulate`` (and ``agent``) and the extra PNGs of ``plot``."""

from __future__ import annotations

import click


def foxglove_options(f, what: str = "the run live to Foxglove on ws://localhost:PORT (the "
                                      "simulation then runs in real time)."):
    f = click.option("--foxglove-port", type=click.IntRange(0, 65535), default=8765,
                     show_default=True, help="Port of the --foxglove WebSocket server.")(f)
    return click.option("--foxglove", is_flag=True, help=f"Serve {what}")(f)


def agent_foxglove_options(f):
    return foxglove_options(f, "this agent's state, commands, plan and link live to Foxglove "
                               "on ws://localhost:PORT (off the control loop).")


def start_live(config, port: int):
    from dmpc_codegen.export.live import LiveRun

    live = LiveRun(config, port)
    click.echo(f"foxglove: open a Foxglove WebSocket connection to ws://localhost:"
               f"{live.view.port}", err=True)
    return live


def start_agent_view(config, role: str, port: int):
    """``agent --foxglove``: the live view (started before the handshake) and the runner's
    observer that feeds it."""
    from dmpc_codegen.export.live import AgentFeed, LiveView

    view = LiveView(config, port, deploy=True)
    click.echo(f"{role}: foxglove: open a Foxglove WebSocket connection to ws://localhost:"
               f"{view.port}", err=True)
    return view, AgentFeed(view, role)


def plot_deployed(run_dir, uav_log: str, usv_log: str, sample_time: float):
    """Message latency and plan age of both agents, from their logs."""
    from dmpc_codegen.deploy.log import AgentLog
    from dmpc_codegen.export.plots import plot_deployment

    logs = {"uav": AgentLog.read(uav_log).rows, "usv": AgentLog.read(usv_log).rows}
    return plot_deployment(run_dir, logs, sample_time)
