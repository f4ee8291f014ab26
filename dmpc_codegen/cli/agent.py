"""``dmpc-codegen agent uav|usv``: one deployed agent in real time over Zenoh."""

from __future__ import annotations

import signal
import sys

import click

from dmpc_codegen.config import ALGORITHMS
from dmpc_codegen.deploy.handshake import START_TIMEOUT_S

from .common import backend_options, options_named_by_flags
from .live import agent_foxglove_options, start_agent_view


def _options(f):
    f = agent_foxglove_options(f)  # applied first: listed last in --help
    for option in reversed([
        click.option("--config", "config_path", required=True,
                     help="Scenario YAML; both agents must use the same one."),
        click.option("--algorithm", type=click.Choice(ALGORITHMS), default=None,
                     help="Override the scenario's algorithm."),
        backend_options(default="compiled"),
        click.option("--listen", multiple=True, metavar="ENDPOINT",
                     help="Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable)."),
        click.option("--peer", multiple=True, metavar="ENDPOINT",
                     help="Zenoh endpoint of the other agent, e.g. tcp/10.0.0.2:7447 (repeatable)."),
        click.option("--log", "log_path", default=None,
                     help="JSON-lines log [default: runs/agent_<role>.jsonl]."),
        click.option("--drop-window", "drop_windows", multiple=True, metavar="START:DURATION",
                     help="Send nothing in [START, START+DURATION) s after the start "
                          "(repeatable) [default: the scenario's comms.dropouts]."),
        click.option("--loss", "loss_probability", type=float, default=None,
                     help="Probability that a sent message is dropped [default: the "
                          "scenario's comms.loss_probability]."),
        click.option("--seed", type=int, default=None, help="Seed of --loss [default: config seed]."),
        click.option("--start-timeout", "start_timeout_s", type=float, default=START_TIMEOUT_S,
                     show_default=True, help="Seconds to wait for the other agent."),
        click.option("--silence-timeout", "silence_timeout_s", type=float, default=None,
                     help="USV: stop after this many silent seconds [default: 5 + longest "
                          "drop window]."),
        click.option("--guard-after", "guard_after_steps", type=click.IntRange(min=1), default=None,
                     help="UAV: hold the safe height once the newest USV message is this "
                          "many steps old [default: N or 1 s, whichever is shorter]."),
        click.option("--no-guard", is_flag=True, help="UAV: disable the stale-plan guard."),
        click.option("--prefix", default="dmpc", show_default=True,
                     help="Zenoh key prefix (separates several vehicle pairs)."),
        click.option("--vehicle", default="sim", show_default=True,
                     metavar="sim|mavlink:CONNECTION",
                     help="The vehicle: the project's simulated plant, or an autopilot over "
                          "MAVLink (pymavlink connection string, e.g. "
                          "mavlink:udpin:0.0.0.0:14540 or mavlink:/dev/ttyUSB0)."),
        click.option("--baud", type=click.IntRange(min=1), default=None,
                     help="Serial baud rate of a MAVLink serial device [default: 921600]."),
        click.option("--origin", default=None, metavar="LAT,LON,ALT",
                     help="MAVLink: the shared local origin, sent to the autopilot as "
                          "SET_GPS_GLOBAL_ORIGIN (give both agents the same)."),
        click.option("--deck-height", "deck_height_m", type=float, default=0.0,
                     show_default=True,
                     help="MAVLink UAV: height of the pad over the shared origin (m), used "
                          "when no downward DISTANCE_SENSOR reports; MAVLink USV with "
                          "landing.deck: predicted: the pad's rest height over it."),
        click.option("--pad-lever-arm", "pad_lever_arm", default=None, metavar="X,Y,Z",
                     help="MAVLink USV with landing.deck: predicted: the pad from the "
                          "autopilot's IMU, body x forward, y left, z up (m) [default: the "
                          "config's world.sea.pad_lever_arm_m]."),
        click.option("--autopilot-sysid", type=click.IntRange(1, 255), default=None,
                     help="MAVLink: lock onto this system id's autopilot only [default: the "
                          "first autopilot heard]; every other sender is ignored."),
        click.option("--mavlink-key-file", default=None, metavar="FILE",
                     help="MAVLink 2 signing: the key is SHA-256 of this passphrase file "
                          "(>= 16 bytes; MAVProxy's `signing setup PASSPHRASE`); sign, and "
                          "refuse unsigned messages."),
        click.option("--key-file", default=None, metavar="FILE",
                     help="Shared link key (>= 16 bytes, same file on both agents): frames "
                          "carry and require an HMAC-SHA256 tag [default: $DMPC_LINK_KEY_FILE, "
                          "else none: CRC-32 only, which is not authentication]."),
    ]):
        f = option(f)
    return f


class _Signals:
    """SIGINT and SIGTERM both stop the agent like Ctrl-C (the log gets its footer, the peer
    a BYE); the exit status then says which one: 128 + signal number (130 for Ctrl-C)."""

    def __init__(self):
        self.received: int | None = None

    def __call__(self, signum, frame):
        self.received = signum
        raise KeyboardInterrupt

    def install(self) -> None:
        signal.signal(signal.SIGINT, self)
        signal.signal(signal.SIGTERM, self)

    def exit_status(self) -> int:
        return 128 + (self.received or signal.SIGINT)


def _run(role: str, **kwargs) -> None:
    signals = _Signals()
    signals.install()
    try:
        _serve(role, **kwargs)
    except KeyboardInterrupt:  # before or after the loop (which handles its own)
        click.echo(f"{role}: interrupted", err=True)
        sys.exit(signals.exit_status())
    if signals.received is not None:
        sys.exit(signals.exit_status())


def _serve(role: str, **kwargs) -> None:
    from dmpc_codegen.deploy.app import AgentSpec, build_runner
    from dmpc_codegen.sim.simulator import single_threaded_blas

    kwargs["listen"], kwargs["peers"] = list(kwargs["listen"]), list(kwargs.pop("peer"))
    kwargs["drop_windows"] = list(kwargs["drop_windows"])
    foxglove, foxglove_port = kwargs.pop("foxglove"), kwargs.pop("foxglove_port")
    view = feed = None
    if foxglove:  # before the solvers and the vehicle, so that a port in use fails first
        from dmpc_codegen.config import load_config
        view, feed = start_agent_view(load_config(kwargs["config_path"]), role, foxglove_port)
    try:
        with options_named_by_flags():
            runner = build_runner(AgentSpec(role=role, **kwargs))
    except BaseException:
        if view is not None:
            view.close()
        raise
    runner.observer = feed
    # Hand the GIL over within 0.5 ms (default 5 ms), so that Zenoh's receive callback is not
    # held up by the cascade's outer-problem thread.
    sys.setswitchinterval(0.0005)
    for note in getattr(runner.vehicle, "notes", ()):
        click.echo(f"{role}: {note}", err=True)
    try:  # a signal may arrive before run() has taken over: close the session anyway
        click.echo(f"{role}: waiting for the {'USV' if role == 'uav' else 'UAV'} agent "
                   f"(listen {kwargs['listen']}, peer {kwargs['peers']})", err=True)
        with single_threaded_blas():  # as simulate: the deck refits took ~300× longer threaded
            footer = runner.run()
    finally:
        runner.transport.close()
        if view is not None:
            view.close()
    lat = footer["latency_ms"]
    click.echo(f"{role}: stopped ({footer['stop_reason']}); log {runner.log.path}; "
               f"overruns {footer['overruns']}; received {footer['decoder'].get('accepted', 0)}, "
               f"rejected {sum(v for k, v in footer['decoder'].items() if k != 'accepted')}; "
               f"latency median {lat['median'] if lat['median'] is None else round(lat['median'], 3)} ms")


@click.group()
def agent() -> None:
    """Run the UAV or the USV agent as its own process (real time, Zenoh transport)."""


@agent.command("uav")
@_options
def agent_uav(**kwargs) -> None:
    """The UAV agent: solves its problems at 1/T_s and flies its (simulated) vehicle."""
    _run("uav", **kwargs)


@agent.command("usv")
@_options
def agent_usv(**kwargs) -> None:
    """The USV agent: solves its problem at 1/T_s and steers its (simulated) boat."""
    _run("usv", **kwargs)
