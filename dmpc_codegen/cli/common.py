"""CLI plumbing shared by the subcommands."""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator
from contextlib import contextmanager

import click

from dmpc_codegen.errors import DmpcError, OptionError

EXIT_INTERRUPTED = 130
"""128 + SIGINT, what a shell reports for a command stopped by Ctrl-C."""


class DmpcGroup(click.Group):
    """A click group that turns every DmpcError or OSError into one line on stderr, exit 2,
    and Ctrl-C into "Interrupted.", exit 130.

    A Ctrl-C that arrives during an OSQP solve is caught by OSQP's own SIGINT handler; the
    backends hand it back as KeyboardInterrupt (backends/osqp_status.py), so it lands here
    too instead of counting as a failed solve. No signal handler is installed anywhere, so
    the library stays callable from worker threads.
    """

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            click.echo("Interrupted.", err=True)
            sys.exit(EXIT_INTERRUPTED)
        except DmpcError as exc:
            click.echo(f"Error: {exc}", err=True)
            sys.exit(2)
        except OSError as exc:  # unwritable --out, a directory given as a file, ...
            where = f"{exc.filename}: " if exc.filename else ""
            click.echo(f"Error: {where}{exc.strerror or exc}", err=True)
            sys.exit(2)


DEFAULT_CONFIG = "configs/paper.yaml"

config_option = click.option(
    "--config", "config_path", default=DEFAULT_CONFIG, show_default=True,
    help="YAML config (a scenario file or the paper defaults).")


def config_file_or_option(positional: str | None, option: str | None, what: str = "CONFIG_FILE",
                          default: str | None = DEFAULT_CONFIG) -> str:
    """The config path of a command taking ``--config FILE`` and the positional alias ``what``
    (not two different ones); without either, ``default`` (None: the config is required)."""
    if positional and option and positional != option:
        raise click.UsageError(f"two configs given: {what} {positional!r} and --config "
                               f"{option!r}; give the config once")
    path = option or positional or default
    if not path:
        raise click.UsageError(f"give the config: --config FILE (or {what})")
    return path


@contextmanager
def options_named_by_flags() -> Iterator[None]:
    """Show an :class:`OptionError` raised inside under the current command's flag for the
    field (``start_timeout_s`` ──► ``--start-timeout``): the library names fields, not flags."""
    command = click.get_current_context().command
    try:
        yield
    except OptionError as exc:
        flags = {p.name: p.opts[0] for p in command.params if isinstance(p, click.Option)}
        raise DmpcError(f"{flags.get(exc.option, exc.option)}: {exc.reason}") from None


def int_list(ctx: click.Context, param: click.Parameter, value: str) -> list[int]:
    """Parse '100,1000' into [100, 1000] (a click callback)."""
    try:
        values = [int(v) for v in value.split(",") if v.strip()]
    except ValueError:
        raise click.BadParameter(f"expected comma-separated integers, got {value!r}") from None
    if not values:
        raise click.BadParameter("expected at least one integer")
    return values


def algorithm_list(ctx: click.Context, param: click.Parameter, value: str) -> list[str]:
    """Parse 'distributed,cascade' into known algorithm names (a click callback)."""
    from dmpc_codegen.config import ALGORITHMS

    names = [a.strip() for a in value.split(",") if a.strip()]
    unknown = [a for a in names if a not in ALGORITHMS]
    if unknown or not names:
        raise click.BadParameter(f"unknown {unknown}; choose from {', '.join(ALGORITHMS)}")
    return names



class FiniteFloatRange(click.FloatRange):
    """``click.FloatRange`` that also refuses nan and ±inf (nan compares false with every
    bound, so FloatRange lets it through, and inf passes any lower bound)."""

    def convert(self, value, param, ctx):
        number = super().convert(value, param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return number


def backend_options(command=None, *, default: str = "python"):
    """``--backend`` (any registered backend; ``default`` unless given) and ``--solver-dir``
    (alias ``--solvers``) of the commands that fly landings; ``@backend_options`` or
    ``@backend_options(default="compiled")``."""
    from dmpc_codegen.backends import BACKENDS  # the CLI's start-up imports only click

    if command is None:
        return lambda command: backend_options(command, default=default)
    command = click.option("--solver-dir", "--solvers", "solver_dir", default="generated",
                           show_default=True, help="Folder of generated solvers (compiled "
                           "backend); --solvers is an alias.")(command)
    return click.option("--backend", type=click.Choice(BACKENDS), default=default,
                        show_default=True, help="QP solver backend.")(command)
