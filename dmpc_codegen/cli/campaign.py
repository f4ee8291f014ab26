"""``dmpc-codegen campaign run | report | replay``."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from dmpc_codegen.backends import BACKENDS
from dmpc_codegen.campaign import report as reporting
from dmpc_codegen.campaign import runner
from dmpc_codegen.campaign.record import RunRecord
from dmpc_codegen.campaign.replay import replay as replay_run
from dmpc_codegen.campaign.solvers import compile_jobs, generate_sets
from dmpc_codegen.codegen.build import available_cores


@click.group()
def campaign() -> None:
    """Thousands of randomized landings from one spec, locally or on a Dask cluster."""


SOLVER_ROOT_HELP = ("Compiled backend: root of the solver sets, one <key>/ folder per "
                    "distinct set of QPs (qp_fingerprint), the same path on every worker  "
                    "[default: OUT/solvers].")


@campaign.command("run")
@click.argument("spec_path", metavar="SPEC.yaml")
@click.option("--out", "out_dir", required=True, help="Campaign folder (results, report).")
@click.option("--workers", type=click.IntRange(min=0), default=None,
              help="Local worker processes; 0 runs serially here; also the most compiles "
                   "at a time here (--backend compiled), with --scheduler too, never more "
                   "than the cores  [default: CPU cores].")
@click.option("--scheduler", default=None,
              help="Address of an existing Dask scheduler (tcp://host:8786) instead of "
                   "local processes; needs the cluster extra.")
@click.option("--backend", type=click.Choice(BACKENDS), default="python", show_default=True,
              help="QP solver backend of every run.")
@click.option("--solver-dir", "--solvers", "solver_dir", default=None,
              help=SOLVER_ROOT_HELP)
@click.option("--resume", is_flag=True, help="Finish a campaign folder: skip finished runs.")
@click.option("--limit", type=click.IntRange(min=1), default=None,
              help="Only the first K runs (a try-out): they fly at once, the other "
                   "draws are checked after.")
def run_command(spec_path: str, out_dir: str, workers: int | None, scheduler: str | None,
                backend: str, solver_dir: str | None, resume: bool, limit: int | None) -> None:
    """Run every landing of SPEC.yaml; each finished run is durable at once."""
    prepared = runner.prepare(spec_path, out_dir, resume=resume, limit=limit,
                              progress=_checking)
    jobs = compile_jobs(workers)
    workers = available_cores() if workers is None else workers
    executor = runner.dask_executor(scheduler) if scheduler else runner.local_pool(workers)
    try:
        with executor as pool, _Bar(len(prepared.tasks)) as bar:
            outcome = runner.run(prepared, pool, backend, solver_dir, on_done=bar.record,
                                 jobs=jobs, report=bar.write,
                                 on_skipped=bar.skipped)
    except KeyboardInterrupt:
        click.echo(f"\nInterrupted: finished runs are kept in {out_dir}; continue with --resume.",
                   err=True)
        sys.exit(130)
    finally:
        prepared.close()
    click.echo(f"{outcome.finished} runs finished, {outcome.skipped} already done, "
               f"{outcome.errors} raised; results in {out_dir}/results.parquet")
    rest = runner.spec_size(prepared) - len(prepared.tasks)
    if rest > 0:
        click.echo(f"checking the other {rest} draws for the full run (Ctrl-C skips this; "
                   "the full run checks them before it flies)", err=True)
        runner.check_rest(prepared, _checking)
    if outcome.errors:
        sys.exit(1)


def _checking(tasks):
    """A progress bar over the draws being checked, shown once it takes a second."""
    from tqdm import tqdm
    return tqdm(tasks, desc="checking draws", unit="run", file=sys.stderr, delay=1.0,
                dynamic_ncols=True, leave=False)


class _Bar:
    """tqdm bar with the running landed / unsafe / error counts."""

    def __init__(self, total: int):
        from tqdm import tqdm
        self.bar = tqdm(total=total, unit="run", file=sys.stderr, dynamic_ncols=True)
        self.counts = {"landed": 0, "unsafe": 0, "errors": 0}

    def record(self, record: RunRecord) -> None:
        self.counts["landed"] += record.landed
        self.counts["unsafe"] += record.unsafe
        self.counts["errors"] += record.error is not None
        self.bar.set_postfix(self.counts, refresh=False)
        self.bar.update()

    def skipped(self, count: int) -> None:
        """Runs a resume finds finished: counted done, so the bar's rate and ETA are the
        pending runs'."""
        self.bar.initial = self.bar.n = self.bar.last_print_n = count  # as tqdm(initial=…)
        self.bar.refresh()

    def write(self, line: str) -> None:
        self.bar.write(line, file=sys.stderr)

    def __enter__(self) -> _Bar:
        return self

    def __exit__(self, *exc) -> None:
        self.bar.close()


@campaign.command("solvers")
@click.argument("spec_path", metavar="SPEC.yaml")
@click.option("--solver-dir", "--solvers", "solver_dir", required=True,
              help="Root of the solver sets: the --solver-dir (or OUT/solvers) of the "
                   "campaign run, as its workers see it.")
@click.option("--limit", type=click.IntRange(min=1), default=None,
              help="Only the solvers of the first K runs.")
@click.option("--jobs", type=click.IntRange(min=1), default=compile_jobs(),
              show_default="CPU cores", help="Parallel compiles.")
def solvers_command(spec_path: str, solver_dir: str, limit: int | None, jobs: int) -> None:
    """Generate the compiled solvers of SPEC.yaml's runs under --solver-dir, one set per
    distinct set of QPs (what `campaign run --backend compiled` does first; here for a worker node
    that does not share the campaign's filesystem)."""
    sets = runner.spec_solver_sets(spec_path, limit, _checking)
    click.echo(f"{len(sets)} solver sets (distinct QPs) in {solver_dir}", err=True)
    generate_sets(sets, solver_dir, jobs, report=lambda line: click.echo(line, err=True))
    click.echo(f"{sum(len(s.solvers) for s in sets)} solvers ready in "
               f"{Path(solver_dir).resolve()}")


@campaign.command("report")
@click.argument("out_dir", metavar="DIR")
def report_command(out_dir: str) -> None:
    """Write DIR/report.md and DIR/plots/ from a campaign's results."""
    path = reporting.write_report(runner.open_campaign(out_dir),
                                  note=lambda line: click.echo(line, err=True))
    click.echo(f"wrote {path}")


@campaign.command("replay")
@click.argument("out_dir", metavar="DIR")
@click.argument("run_id")
@click.option("--out", "run_dir", default=None,
              help="Run directory to write  [default: DIR/replays/RUN_ID].")
@click.option("--backend", type=click.Choice(BACKENDS), default="python", show_default=True,
              help="QP solver backend.")
@click.option("--solver-dir", "--solvers", "solver_dir", default=None,
              help=SOLVER_ROOT_HELP.replace("OUT/", "DIR/"))
@click.option("--no-plots", is_flag=True, help="Skip the PNG plots.")
def replay_command(out_dir: str, run_id: str, run_dir: str | None, backend: str,
                   solver_dir: str | None, no_plots: bool) -> None:
    """Fly run RUN_ID of campaign DIR again, exactly, and write a normal run directory."""
    result, path = replay_run(runner.open_campaign(out_dir), run_id, backend, solver_dir,
                              run_dir, plots=not no_plots)
    s = result.summary
    click.echo(f"{run_id}: landed={s['landed']} min_safety_margin_m={s['min_safety_margin_m']:.4f}"
               f" ──► {path}")
