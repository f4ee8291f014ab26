"""``dmpc-codegen simulate`` and ``dmpc-codegen plot``."""

from __future__ import annotations

import sys

import click

from dmpc_codegen.config import ALGORITHMS, load_config
from dmpc_codegen.record.summary import RunSummary
from dmpc_codegen.sim.output import check_run_dir, read_run, write_run
from dmpc_codegen.sim.plots import plot_run
from dmpc_codegen.sim.simulator import simulate as run_simulation, single_threaded_blas

from .common import backend_options, config_file_or_option
from .live import foxglove_options, plot_deployed, start_live

SUMMARY_LINES = ("algorithm", "backend", "horizon", "landed", "touchdown_outcome",
                 "landing_time_s", "touchdown_distance_m", "touchdown_relative_speed_mps",
                 "touchdown_vertical_speed_mps",
                 "safety_violation_steps", "min_safety_margin_m", "deadline_misses",
                 "guard_steps", "messages_sent", "messages_lost", "realtime_factor")
EXIT_STRICT = 1
"""--strict: the run did not land, violated the safety region or applied fallbacks."""


def echo_summary(summary: RunSummary) -> None:
    for key in SUMMARY_LINES:
        value = summary[key]
        click.echo(f"  {key:<30} {value:.3f}" if isinstance(value, float)
                   else f"  {key:<30} {value}")
    failures = summary.qp_failures
    click.echo(f"  {'qp_failures (uav / usv)':<30} {failures['uav']} / {failures['usv']}")
    fallbacks = summary.fallbacks_applied
    click.echo(f"  {'fallbacks_applied':<30} {sum(fallbacks.values())} ("
               + ", ".join(f"{k} {v}" for k, v in fallbacks.items()) + ")")
    for key in ("nan_margin_steps", "no_plan_holds"):  # shown only when they happened
        if summary[key]:
            click.echo(f"  {key:<30} {summary[key]}")
    timing = summary.iteration_ms
    if timing["median"] is not None:
        click.echo(f"  {'iteration_ms (median/p95/max)':<30} {timing['median']:.2f} / "
                   f"{timing['p95']:.2f} / {timing['max']:.2f}")


def strict_failures(summary: RunSummary) -> list[str]:
    """Why ``--strict`` fails this run (empty: it passes)."""
    reasons = []
    if not summary.landed:
        reasons.append("did not land")
    if summary.safety_violation_steps:
        reasons.append(f"{summary.safety_violation_steps} safety violation steps")
    applied = sum(summary.fallbacks_applied.values())
    if applied:
        reasons.append(f"{applied} fallbacks applied")
    return reasons


def exit_if_strict(strict: bool, summary: RunSummary) -> None:
    reasons = strict_failures(summary) if strict else []
    if reasons:
        click.echo(f"strict: {'; '.join(reasons)}", err=True)
        sys.exit(EXIT_STRICT)


def _default_run_dir(scenario: str, algorithm: str) -> str:
    stem = scenario.replace("\\", "/").rsplit("/", 1)[-1].rsplit(".", 1)[0]
    return f"runs/{stem}_{algorithm}"


@click.command()
@click.argument("scenario", required=False)
@click.option("--config", "config_path", default=None, metavar="FILE",
              help="Scenario YAML (the positional SCENARIO is an alias).")
@click.option("--algorithm", type=click.Choice(ALGORITHMS), default=None,
              help="Override the scenario's algorithm.")
@backend_options
@click.option("--out", "out_dir", default=None,
              help="Run directory, replaced atomically [default: runs/<scenario>_<algorithm>].")
@click.option("--no-plots", is_flag=True, help="Skip the PNG plots.")
@click.option("--strict", is_flag=True,
              help="Exit 1 when the run did not land, violated the safety region or applied "
              "fallbacks (for scripts and CI).")
@foxglove_options
def simulate(scenario: str | None, config_path: str | None, algorithm: str | None,
             backend: str, solver_dir: str, out_dir: str | None, no_plots: bool,
             strict: bool, foxglove: bool, foxglove_port: int) -> None:
    """Simulate a landing on a scenario (YAML) and write a run directory.

    Ctrl-C stops the run and exits 130 without writing the run directory.
    """
    scenario = config_file_or_option(scenario, config_path, "SCENARIO", default=None)
    config = load_config(scenario)
    algorithm = algorithm or config.algorithm
    out_dir = out_dir or _default_run_dir(scenario, algorithm)
    check_run_dir(out_dir)  # fail before the run, not after it
    steps = int(round(config.duration_s / config.sample_time))
    with click.progressbar(length=steps, label=f"{algorithm}",
                           file=sys.stderr) as bar:
        state = {"done": 0}

        def progress(done: int, total: int) -> None:
            bar.update(done - state["done"])
            state["done"] = done

        live = start_live(config, foxglove_port) if foxglove else None
        try:
            with single_threaded_blas():
                result = run_simulation(config, algorithm, backend, solver_dir, progress,
                                        stop=live.feed if live else None,
                                        plans=live.plans if live else None)
            if live:
                live.feed.finish(result.rows)
        finally:
            if live:
                live.close()
        bar.update(steps - state["done"])
    run_dir = write_run(out_dir, config, result.rows, result.summary, plots=not no_plots,
                        plans=result.plans)
    click.echo(f"run directory: {run_dir}")
    echo_summary(result.summary)
    exit_if_strict(strict, result.summary)


@click.command()
@click.argument("run_dir", required=False)
@click.option("--merge", nargs=2, default=None, metavar="UAV_LOG USV_LOG",
              help="First merge two `dmpc-codegen agent` logs into a run directory (--out).")
@click.option("--out", "out_dir", default=None,
              help="Run directory written by --merge [default: RUN_DIR or runs/deployed].")
@click.option("--strict", is_flag=True,
              help="With --merge: exit 1 when the run did not land, violated the safety "
              "region or applied fallbacks.")
def plot(run_dir: str | None, merge: tuple[str, str] | None, out_dir: str | None,
         strict: bool) -> None:
    """Redraw the plots of RUN_DIR from its time series (or of merged agent logs)."""
    summary = None
    if merge:
        from dmpc_codegen.deploy.merge import merge_logs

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
    if merge:
        click.echo(str(plot_deployed(run_dir, *merge, config.sample_time)))
    exit_if_strict(strict and bool(merge), summary)
