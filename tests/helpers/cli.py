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
