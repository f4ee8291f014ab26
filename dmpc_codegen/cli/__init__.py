"""The ``dmpc-codegen`` command line (installed as ``dmpc_codegen.cli``).

Importing this package loads only click: each subcommand's module (and with it CasADi,
SciPy, matplotlib, Zenoh …) is imported when that command runs, inside the group's
``invoke``, so a Ctrl-C during those seconds of imports is "Interrupted.", exit 130, like one
during the run (and ``check`` does not wait for the campaign's imports).
"""

from __future__ import annotations

import importlib
import os
import sys

import click

from .common import EXIT_INTERRUPTED, DmpcGroup

COMMANDS = {
    "check": "check:check", "schema": "schema:schema", "bench": "bench:bench",
    "simulate": "simulate:simulate", "plot": "simulate:plot", "generate": "generate:generate",
    "agent": "agent:agent", "vehicle-sim": "vehicle_sim:vehicle_sim",
    "campaign": "campaign:campaign", "export": "export:export",
}
"""Command name → "module:attribute" in this package."""


class LazyGroup(DmpcGroup):
    """A DmpcGroup whose subcommands are imported from COMMANDS when first asked for."""

    def list_commands(self, ctx: click.Context | None) -> list[str]:
        return sorted(set(self.commands) | set(COMMANDS))

    def get_command(self, ctx: click.Context | None, name: str) -> click.Command | None:
        if name not in self.commands and name in COMMANDS:
            module, attribute = COMMANDS[name].split(":")
            try:
                loaded = importlib.import_module(f"{__name__}.{module}")
            except KeyboardInterrupt:
                _interrupted_while_importing()
            self.add_command(getattr(loaded, attribute), name)
        return self.commands.get(name)


def _interrupted_while_importing() -> None:
    """Ctrl-C during a command's imports: nothing has started, so leave at once. A normal
    exit would finalize extension modules whose import was cut short (CasADi, Zenoh …):
    that can abort the interpreter ("Fatal Python error … finalizing") or end it by SIGINT."""
    click.echo("Interrupted.", err=True)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(EXIT_INTERRUPTED)


@click.group(cls=LazyGroup)
@click.version_option(package_name="dmpc-codegen")
def main() -> None:
    """Distributed MPC for landing a UAV on a USV, with generated embedded solvers."""
