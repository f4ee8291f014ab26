"""``dmpc-codegen simulate`` and ``dmpc-codegen plot``."""

from __future__ import annotations

from pathlib import Path

import click

from dmpc_codegen.config import ALGORITHMS, load_config
from dmpc_codegen.sim.output import read_run, write_run
from dmpc_codegen.sim.plots import plot_run
from dmpc_codegen.sim.simulator import simulate as run_simulation

SUMMARY_LINES = ("algorithm", "backend", "horizon", "landed", "landing_time_s",
                 "touchdown_distance_m", "touchdown_vertical_speed_mps",
                 "safety_violation_steps", "min_safety_margin_m", "deadline_misses",
                 "messages_sent", "messages_lost", "realtime_factor")


def echo_summary(summary: dict) -> None:
    for key in SUMMARY_LINES:
        value = summary.get(key)
        click.echo(f"  {key:<30} {value:.3f}" if isinstance(value, float)
                   else f"  {key:<30} {value}")
    timing = summary["iteration_ms"]
    if timing["median"] is not None:
        click.echo(f"  {'iteration_ms (median/p95/max)':<30} {timing['median']:.2f} / "
                   f"{timing['p95']:.2f} / {timing['max']:.2f}")


@click.command()
@click.argument("scenario")
@click.option("--algorithm", type=click.Choice(ALGORITHMS), default=None,
              help="Override the scenario's algorithm.")
@click.option("--backend", type=click.Choice(["python", "compiled"]), default="python",
              show_default=True, help="QP solver backend.")
@click.option("--solvers", "solver_dir", default="generated", show_default=True,
              help="Folder of generated solvers (compiled backend).")
@click.option("--out", "out_dir", default=None,
              help="Run directory [default: runs/<scenario>_<algorithm>].")
@click.option("--no-plots", is_flag=True, help="Skip the PNG plots.")
def simulate(scenario: str, algorithm: str | None, backend: str, solver_dir: str,
             out_dir: str | None, no_plots: bool) -> None:
    """Simulate a landing on SCENARIO (YAML) and write a run directory."""
    config = load_config(scenario)
    algorithm = algorithm or config.algorithm
    if out_dir is None:
        stem = scenario.replace("\\", "/").rsplit("/", 1)[-1].rsplit(".", 1)[0]
        out_dir = f"runs/{stem}_{algorithm}"
    Path(out_dir).mkdir(parents=True, exist_ok=True)  # fail before the run, not after it
    steps = int(round(config.duration_s / config.sample_time))
    with click.progressbar(length=steps, label=f"{algorithm}", file=click.get_text_stream("stderr")) as bar:
        state = {"done": 0}

        def progress(done: int, total: int) -> None:
            bar.update(done - state["done"])
            state["done"] = done

        result = run_simulation(config, algorithm, backend, solver_dir, progress)
        bar.update(steps - state["done"])
    run_dir = write_run(out_dir, config, result.rows, result.summary, plots=not no_plots)
    click.echo(f"run directory: {run_dir}")
    echo_summary(result.summary)


@click.command()
@click.argument("run_dir", required=False)
@click.option("--merge", nargs=2, default=None, metavar="UAV_LOG USV_LOG",
              help="First merge two `dmpc-codegen agent` logs into a run directory (--out).")
@click.option("--out", "out_dir", default=None, help="Run directory written by --merge.")
def plot(run_dir: str | None, merge: tuple[str, str] | None, out_dir: str | None) -> None:
    """Redraw the plots of RUN_DIR from its time series (or of merged agent logs)."""
    if merge:
        from dmpc_codegen.deploy.merge import merge_logs  # noqa: PLC0415

        config, rows, summary = merge_logs(*merge)
        run_dir = str(write_run(out_dir or run_dir or "runs/deployed", config, rows, summary,
                                plots=False))
        click.echo(f"run directory: {run_dir}")
        echo_summary(summary)
    elif run_dir is None:
        raise click.UsageError("give RUN_DIR, or --merge UAV_LOG USV_LOG [--out RUN_DIR]")
    config, rows, summary = read_run(run_dir)
    for path in plot_run(run_dir, config, rows, summary):
        click.echo(str(path))
