"""The Foxglove options of ``simulate`` (and ``agent``) and the extra PNGs of ``plot``."""

from __future__ import annotations

import click


def foxglove_options(f):
    f = click.option("--foxglove-port", type=click.IntRange(0, 65535), default=8765,
                     show_default=True, help="Port of the --foxglove WebSocket server.")(f)
    return click.option("--foxglove", is_flag=True,
                        help="Serve the run live to Foxglove on ws://localhost:PORT (the "
                             "simulation then runs in real time).")(f)


def start_live(config, port: int):
    from dmpc_codegen.export.live import LiveRun

    live = LiveRun(config, port)
    click.echo(f"foxglove: open a Foxglove WebSocket connection to ws://localhost:"
               f"{live.view.port}", err=True)
    return live


def plot_deployed(run_dir, uav_log: str, usv_log: str, sample_time: float):
    """Message latency and plan age of both agents, from their logs."""
    from dmpc_codegen.deploy.merge import read_log
    from dmpc_codegen.export.plots import plot_deployment

    logs = {"uav": read_log(uav_log)["rows"], "usv": read_log(usv_log)["rows"]}
    return plot_deployment(run_dir, logs, sample_time)
