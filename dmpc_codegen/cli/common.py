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


class ListError(click.BadParameter):
    """A bad comma-separated option value: one line naming the flag and the value, exit
    status 2 (click's usage text around it would make it four)."""

    def format_message(self) -> str:
        if self.param is not None and self.param.opts:
            return f"{self.param.opts[0]}: {self.message}"
        return f"{self.param_hint or 'value'}: {self.message}"

    def show(self, file=None) -> None:
        click.echo(f"Error: {self.format_message()}", err=True)


class CommaList(click.ParamType):
    """A comma-separated option value, 'a,b' ──► ('a', 'b'): each item parsed by ``item``
    (a ValueError's text says what is wrong with it) and, with ``choices`` (or a function giving them,
    imported only when the option is used), one of them; ``everything`` is a word standing
    for all the choices. Blanks between commas are ignored; an item given twice and, unless
    ``empty``, no item at all are refused. ``what`` names an item in the errors."""

    name = "list"

    def __init__(self, what: str, choices=None, item=str, everything: str | None = None,
                 empty: bool = False):
        self.what, self.item, self.everything, self.empty = what, item, everything, empty
        self._choices = choices

    def choices(self) -> tuple | None:
        chosen = self._choices() if callable(self._choices) else self._choices
        return None if chosen is None else tuple(chosen)

    def convert(self, value, param, ctx) -> tuple:
        if isinstance(value, tuple):  # converted already (a default given as a tuple)
            return value
        items: list = []
        for part in filter(None, (p.strip() for p in str(value).split(","))):
            parsed = self._parse(part, value, param, ctx)
            if any(p in items for p in parsed) and part != self.everything:
                self.fail(f"{self.what} {part!r} given twice in {value!r}", param, ctx)
            items += [p for p in parsed if p not in items]
        if not items and not self.empty:
            self.fail(f"no {self.what}s in {value!r}; give at least one{self._valid()}", param,
                      ctx)
        return tuple(items)

    def _parse(self, part: str, value, param, ctx) -> list:
        choices = self.choices()
        if self.everything is not None and part == self.everything:
            return list(choices or ())
        where = "" if str(value).strip() == part else f" in {value!r}"
        try:
            parsed = self.item(part)
        except ValueError as exc:
            self.fail(f"{self.what} {part!r}{where}: {exc}", param, ctx)
        if choices is not None and parsed not in choices:
            self.fail(f"unknown {self.what} {part!r}{where}{self._valid()}", param, ctx)
        return [parsed]

    def _valid(self) -> str:
        choices = self.choices()
        if choices is None:
            return ""
        names = [self.everything] * (self.everything is not None) + [str(c) for c in choices]
        return f"; valid {self.what}s are: {', '.join(names)}"

    def fail(self, message: str, param=None, ctx=None):
        raise ListError(message, ctx=ctx, param=param)


def integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise ValueError("not an integer") from None


def _horizon(text: str) -> int:
    from dmpc_codegen.config import MAX_HORIZON

    number = integer(text)
    if not 2 <= number <= MAX_HORIZON:
        raise ValueError(f"outside 2…{MAX_HORIZON}")
    return number


def _algorithms() -> tuple[str, ...]:
    from dmpc_codegen.config import ALGORITHMS
    return ALGORITHMS


def _problems() -> tuple[str, ...]:
    from dmpc_codegen.problems import PROBLEM_NAMES
    return tuple(PROBLEM_NAMES)


def _backends() -> tuple[str, ...]:
    from dmpc_codegen.backends import BACKENDS
    return BACKENDS


HORIZONS = CommaList("horizon", item=_horizon)
"""``--horizons 100,1000``: horizons N, each 2 … MAX_HORIZON."""
ALGORITHM_LIST = CommaList("algorithm", _algorithms)
BACKEND_LIST = CommaList("backend", _backends)
PROBLEM_LIST = CommaList("problem name", _problems, everything="all")
"""``--problems vertical,inner_v`` or ``all`` (every problem, in PROBLEM_NAMES order)."""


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
