"""The command line run in the test's own process: no second interpreter to start."""

from __future__ import annotations

import subprocess

from click.testing import CliRunner

from dmpc_codegen.cli import main


def run_main(*args) -> subprocess.CompletedProcess:
    """``dmpc-codegen ARGS`` through its ``main`` (what ``python -m dmpc_codegen.cli`` runs),
    with exit status, stdout and stderr apart as a process gives them. An exception a process
    would have printed as a traceback fails the test."""
    result = CliRunner().invoke(main, [str(a) for a in args], prog_name="dmpc-codegen")
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return subprocess.CompletedProcess(args, result.exit_code, result.stdout, result.stderr)


class Built(AssertionError):
    """A command built what a refused option should have stopped it before."""


def refuse_to_build(*args, **kwargs):
    """A stand-in for what a refused option must stop the command before: raises :class:`Built`."""
    raise Built("built before the options were checked")


def agent_refusing_to_build(monkeypatch):
    """``dmpc-codegen agent ARGS`` through :func:`run_main`, for options refused before anything
    is built: making the solver factory, the Zenoh transport or the vehicle raises
    :class:`Built` (the test fails), and the agent's signal handlers stay out of this process."""
    for name in ("solver_factory", "ZenohTransport", "make_vehicle"):
        monkeypatch.setattr(f"dmpc_codegen.deploy.app.{name}", refuse_to_build)
    monkeypatch.setattr("dmpc_codegen.cli.agent._Signals.install", lambda self: None)
    return lambda *args: run_main("agent", *args)
