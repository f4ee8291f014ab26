"""CLI plumbing shared by the subcommands."""

from __future__ import annotations

import sys

import click

from dmpc_codegen.errors import DmpcError


class DmpcGroup(click.Group):
    """A click group that turns every DmpcError or OSError into one line on stderr, exit 2."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except DmpcError as exc:
            click.echo(f"Error: {exc}", err=True)
            sys.exit(2)
        except OSError as exc:  # unwritable --out, a directory given as a file, ...
            where = f"{exc.filename}: " if exc.filename else ""
            click.echo(f"Error: {where}{exc.strerror or exc}", err=True)
            sys.exit(2)


config_option = click.option(
    "--config", "config_path", default="configs/paper.yaml", show_default=True,
    help="YAML config (a scenario file or the paper defaults).")


def int_list(ctx: click.Context, param: click.Parameter, value: str) -> list[int]:
    """Parse '100,1000' into [100, 1000] (a click callback)."""
    try:
        values = [int(v) for v in value.split(",") if v.strip()]
    except ValueError:
        raise click.BadParameter(f"expected comma-separated integers, got {value!r}") from None
    if not values:
        raise click.BadParameter("expected at least one integer")
    return values
