"""``dmpc-codegen export mcap``: a run directory or two agent logs as an MCAP recording."""

from __future__ import annotations

from pathlib import Path

import click


@click.group()
def export() -> None:
    """Export runs for other tools (Foxglove)."""


@export.command("mcap")
@click.argument("run_dir", required=False)
@click.option("--merge", nargs=2, default=None, metavar="UAV_LOG USV_LOG",
              help="Export two `dmpc-codegen agent` logs (a deployed run) instead of RUN_DIR.")
@click.option("--out", "out_path", default=None,
              help="MCAP file [default: RUN_DIR/recording.mcap, or deployed.mcap beside the "
                   "UAV log].")
def export_mcap_command(run_dir: str | None, merge: tuple[str, str] | None,
                        out_path: str | None) -> None:
    """Write RUN_DIR (or merged agent logs) as an MCAP file for Foxglove."""
    from dmpc_codegen.export.mcap_file import export_mcap, load_run

    if merge and run_dir is not None:
        raise click.UsageError(f"give RUN_DIR or --merge UAV_LOG USV_LOG, not both (RUN_DIR {run_dir} "
                               "with --merge)")
    if merge:
        from dmpc_codegen.export.deployed import load_deployed

        run = load_deployed(*merge)
        out = Path(out_path) if out_path else Path(merge[0]).parent / "deployed.mcap"
    elif run_dir is None:
        raise click.UsageError("give RUN_DIR, or --merge UAV_LOG USV_LOG")
    else:
        run = load_run(run_dir)
        out = Path(out_path) if out_path else Path(run_dir) / "recording.mcap"
    if out.is_dir():
        raise click.BadParameter(f"{out} is a directory; give the MCAP file's name, e.g. "
                                 f"{out / 'recording.mcap'}", param_hint="--out")
    path = export_mcap(run, out)
    click.echo(f"{path} ({path.stat().st_size / 1e6:.2f} MB, {len(run.rows) - 1} steps"
               f"{', with plans' if run.plans else ', no plans recorded'})")
