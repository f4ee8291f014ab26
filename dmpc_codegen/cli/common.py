"""CLI plumbing shared by the subcommands."""

from __future__ import annotations

import _thread
import functools
import signal
import sys
import threading
from contextlib import contextmanager

import click

from dmpc_codegen.errors import DmpcError

EXIT_INTERRUPTED = 130
"""128 + SIGINT, what a shell reports for a command stopped by Ctrl-C."""


class DmpcGroup(click.Group):
    """A click group that turns every DmpcError or OSError into one line on stderr, exit 2,
    and Ctrl-C into "interrupted", exit 130."""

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


@contextmanager
def sigint_outside_native_code():
    """Deliver Ctrl-C as KeyboardInterrupt even while a solver's C code is running.

    OSQP installs its own SIGINT handler during every solve: a Ctrl-C arriving then only ends
    that solve ("Solver interrupted", a failed QP) and the run goes on. Here SIGINT is blocked
    in this (main) thread and in the threads it starts, and a watcher thread takes it with
    sigwait and raises KeyboardInterrupt in the main thread, which Python delivers as soon as
    the C call returns (a solve takes milliseconds). Only for commands that run solvers in
    this process and start no subprocesses (a blocked signal mask is inherited on exec).
    Outside the main thread (or without pthread_sigmask) it does nothing.
    """
    if threading.current_thread() is not threading.main_thread() \
            or not hasattr(signal, "pthread_sigmask"):
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    finished = threading.Event()

    def watch() -> None:
        while True:
            signal.sigwait({signal.SIGINT})
            if finished.is_set():
                return
            _thread.interrupt_main(signal.SIGINT)

    watcher = threading.Thread(target=watch, name="sigint-watcher", daemon=True)
    watcher.start()
    try:
        yield
    finally:
        finished.set()
        signal.pthread_kill(watcher.ident, signal.SIGINT)
        watcher.join()
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def interruptible(command):
    """Decorator: run a click command body under :func:`sigint_outside_native_code`."""
    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        with sigint_outside_native_code():
            return command(*args, **kwargs)
    return wrapper
