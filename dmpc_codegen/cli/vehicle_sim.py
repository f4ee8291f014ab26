"""``dmpc-codegen vehicle-sim``: a MAVLink-speaking simulated autopilot (not PX4)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import click

from dmpc_codegen.config import load_config
from dmpc_codegen.errors import DmpcError


@click.command("vehicle-sim")
@click.argument("role", type=click.Choice(["uav", "usv"]))
@click.option("--mavlink", "connection", required=True,
              help="pymavlink connection string, e.g. udpout:127.0.0.1:14540 (the agent "
                   "listens with --vehicle mavlink:udpin:0.0.0.0:14540).")
@click.option("--config", "config_path", default="configs/scenarios/nominal.yaml",
              show_default=True, help="Scenario YAML: the plant, initial state and T_s.")
@click.option("--duration", "duration_s", type=float, default=None,
              help="Seconds to run  [default: the config's duration_s + 30].")
@click.option("--offboard-loss", "offboard_loss_s", type=float, default=1.0, show_default=True,
              help="OFFBOARD with no set-point for this long: failsafe to AUTO.LOITER "
                   "(PX4's COM_OF_LOSS_T).")
@click.option("--stats", "stats_path", default=None,
              help="Write set-point counts, latency and events as JSON here at exit.")
@click.option("--mavlink-key-file", default=None, metavar="FILE",
              help="MAVLink 2 signing, as the agents' --mavlink-key-file: sign, and refuse "
                   "unsigned messages.")
@click.option("--sea-epoch", type=float, default=None, metavar="UNIX_S",
              help="The world's clock started at this Unix time (give the UAV's and the "
                   "USV's the same: one sea) [default: at start].")
def vehicle_sim(role: str, connection: str, config_path: str, duration_s: float | None,
                offboard_loss_s: float, stats_path: str | None,
                mavlink_key_file: str | None, sea_epoch: float | None) -> None:
    """Run ROLE's plant behind a MAVLink connection, speaking PX4's offboard subset."""
    from dmpc_codegen.mavlink.autopilot_sim import SimAutopilot
    from dmpc_codegen.mavlink.link import read_signing_key

    if duration_s is not None:
        _positive_seconds("--duration", duration_s)
    _positive_seconds("--offboard-loss", offboard_loss_s)
    if sea_epoch is not None and not math.isfinite(sea_epoch):
        raise DmpcError(f"--sea-epoch: must be a finite Unix time in seconds, got {sea_epoch}")
    if stats_path:
        _writable_file("--stats", Path(stats_path))
    key = read_signing_key(mavlink_key_file, "--mavlink-key-file")
    config = load_config(config_path)
    sim = SimAutopilot(role, config, connection, offboard_loss_s, signing_key=key,
                       sea_epoch=sea_epoch)
    try:
        sim.run(duration_s or config.duration_s + 30.0)
    except KeyboardInterrupt:
        sys.exit(130)
    finally:
        if stats_path:
            sim.write_stats(stats_path)
        sim.close()
        for t, text in sim.stats.events:
            click.echo(f"  {t:7.3f} s  {text}", err=True)


def _positive_seconds(option: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise DmpcError(f"{option}: must be a positive, finite number of seconds, got {value}")


def _writable_file(option: str, path: Path) -> None:
    """Checked before the run, not after it."""
    if path.is_dir():
        raise DmpcError(f"{option}: {path} is a directory; give a file name")
    if not path.parent.is_dir():
        raise DmpcError(f"{option}: directory {path.parent} does not exist")
