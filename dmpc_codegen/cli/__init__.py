"""The ``dmpc-codegen`` command line (installed as ``dmpc_codegen.cli``)."""

from __future__ import annotations

import click

from .agent import agent
from .bench import bench
from .campaign import campaign
from .check import check
from .common import DmpcGroup
from .export import export
from .generate import generate
from .schema import schema
from .simulate import plot, simulate
from .vehicle_sim import vehicle_sim


@click.group(cls=DmpcGroup)
@click.version_option(package_name="dmpc-codegen")
def main() -> None:
    """Distributed MPC for landing a UAV on a USV, with generated embedded solvers."""


main.add_command(check)
main.add_command(schema)
main.add_command(bench)
main.add_command(simulate)
main.add_command(plot)
main.add_command(generate)
main.add_command(agent)
main.add_command(vehicle_sim)
main.add_command(campaign)
main.add_command(export)
