"""``dmpc-codegen bench zenoh``: round-trip latency of agent frames over Zenoh."""

from __future__ import annotations

import click

from .common import HORIZONS, FiniteFloatRange


@click.command("zenoh")
@click.argument("mode", type=click.Choice(["loopback", "ping", "echo"]), default="loopback")
@click.option("--listen", multiple=True, metavar="ENDPOINT",
              help="Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7450 (ping/echo; repeatable).")
@click.option("--peer", multiple=True, metavar="ENDPOINT",
              help="Zenoh endpoint of the other side, e.g. tcp/HOST:7450 (ping/echo; repeatable).")
@click.option("--port", type=click.IntRange(1, 65535), default=7450, show_default=True,
              help="loopback: the 127.0.0.1 port the echo listens on.")
@click.option("--horizons", default="20,100,1000", show_default=True, type=HORIZONS,
              help="Comma-separated horizons N: one row per trajectory frame size.")
@click.option("--count", type=click.IntRange(min=1), default=400, show_default=True,
              help="Round trips timed per horizon.")
@click.option("--period", "period_s", type=FiniteFloatRange(min=0.0), default=0.05,
              show_default=True, help="Seconds between frames (0.05: the agents' 20 Hz).")
def bench_zenoh(mode: str, listen: tuple[str, ...], peer: tuple[str, ...], port: int,
                horizons: list[int], count: int, period_s: float) -> None:
    """One-way latency (RTT/2) of trajectory frames: `loopback` runs both sides here; on two
    hosts run `echo --listen tcp/0.0.0.0:7450` on one and `ping --peer tcp/HOST:7450` on the
    other."""
    # Zenoh only for this benchmark, not for every `bench` subcommand.
    from dmpc_codegen.deploy import latency
    from dmpc_codegen.deploy.transport import ZenohTransport

    if mode == "loopback":
        rows = latency.loopback(port, horizons, count, period_s)
    else:
        transport = ZenohTransport("uav" if mode == "ping" else "usv", list(listen), list(peer))
        try:
            if mode == "echo":
                click.echo("echoing (Ctrl-C to stop)", err=True)
                try:
                    latency.echo(transport)
                except KeyboardInterrupt:
                    return
            rows = [latency.ping(transport, n, count, period_s) for n in horizons]
        finally:
            transport.close()
    click.echo(latency.format_markdown(rows))
