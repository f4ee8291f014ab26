"""``dmpc-codegen bench``: benchmarks that print tables."""

from __future__ import annotations

import sys

import click

from dmpc_codegen.backends import BACKENDS
from dmpc_codegen.bench import landing_seeds, landings, speed
from dmpc_codegen.bench.qp_scaling import format_markdown, scaling_table
from dmpc_codegen.config import ALGORITHMS, load_config
from dmpc_codegen.errors import DmpcError
from dmpc_codegen.problems import PROBLEM_NAMES

from .bench_zenoh import bench_zenoh
from .common import (ALGORITHM_LIST, BACKEND_LIST, HORIZONS, PROBLEM_LIST, CommaList,
                     FiniteFloatRange, ListError, backend_options, config_option, integer)


@click.group()
def bench() -> None:
    """Benchmarks (each prints a markdown table)."""


bench.add_command(bench_zenoh)


@bench.command("qp")
@config_option
@click.option("--problems", default=",".join(PROBLEM_NAMES), show_default=True,
              type=PROBLEM_LIST, help="Comma-separated problem names, or all.")
@click.option("--horizons", default="100,1000,5000", show_default=True, type=HORIZONS,
              help="Comma-separated horizons N.")
@click.option("--backends", "--backend", "backends", default="python,piqp", show_default=True,
              type=BACKEND_LIST,
              help=f"Comma-separated backends, side by side ({', '.join(BACKENDS)}); objective "
                   "gaps are relative to the first.")
@click.option("--solves", type=click.IntRange(min=2), default=30, show_default=True,
              help="θ draws solved per problem, N and backend (the first 5 are not timed).")
@click.option("--solver-dir", default="generated", show_default=True,
              help="Folder of generated solvers (compiled backend only).")
def bench_qp(config_path: str, problems: tuple[str, ...], horizons: tuple[int, ...], backends: tuple[str, ...],
             solves: int, solver_dir: str) -> None:
    """QP size, build time and, per backend, median solve time, iterations and objective gap
    per problem and horizon."""
    config = load_config(config_path)
    total = len(problems) * len(horizons)
    options = {"compiled": {"generated_dir": solver_dir}}
    with click.progressbar(length=total, label="solving", file=sys.stderr) as bar:
        rows = scaling_table(problems, horizons, config, backends,
                             progress=lambda row: bar.update(1), solves=solves, **options)
    click.echo(format_markdown(rows))


@bench.command("landings")
@click.option("--config", "config_paths", multiple=True, metavar="FILE",
              help="Scenario YAML; repeat for several (replaces --scenarios).")
@click.option("--scenarios", default="configs/scenarios/nominal.yaml,configs/scenarios/comm_loss.yaml",
              show_default=True, type=CommaList("scenario file"),
              help="Comma-separated scenario files.")
@click.option("--algorithms", default="centralized,distributed,cascade", show_default=True,
              type=ALGORITHM_LIST, help="Comma-separated algorithms, each run on every scenario.")
@backend_options
@click.option("--seeds", type=click.IntRange(min=1), default=None,
              help="Fly each scenario with seeds 0..K-1 (links, sea, wind, sensors) and print "
                   "one aggregated row per scenario and algorithm.")
def bench_landings(config_paths: tuple[str, ...], scenarios: tuple[str, ...],
                   algorithms: tuple[str, ...],
                   backend: str, solver_dir: str, seeds: int | None) -> None:
    """Simulate every algorithm on every scenario; one table row per landing (or, with
    ``--seeds``, one row per scenario and algorithm over K seeded runs)."""
    files = list(config_paths or scenarios)
    _load_all(files)
    names = algorithms
    if seeds is not None:
        with click.progressbar(length=len(files) * len(names) * seeds, label="landings",
                               file=sys.stderr) as bar:
            rows = landing_seeds.seed_rows(files, names, seeds, backend, solver_dir,
                                           lambda: bar.update(1))
        click.echo(landing_seeds.format_markdown(rows))
        return
    with click.progressbar(length=len(files) * len(names), label="landings",
                           file=sys.stderr) as bar:
        rows = landings.landing_rows(files, names, backend, solver_dir, lambda: bar.update(1))
    click.echo(landings.format_markdown(rows))


@bench.command("speed")
@click.option("--config", "config_paths", multiple=True, metavar="FILE",
              default=("configs/scenarios/nominal.yaml", "configs/scenarios/everything.yaml"),
              show_default=True, help="Scenario YAML; repeat for several.")
@click.option("--algorithm", type=click.Choice(ALGORITHMS), default=None,
              help="Override the scenarios' algorithm.")
@backend_options
@click.option("--seeds", type=click.IntRange(min=1), default=3, show_default=True,
              help="Fly each scenario with seeds 0..K-1.")
@click.option("--repeats", type=click.IntRange(min=1), default=3, show_default=True,
              help="Times every seed is flown (the runs are interleaved across scenarios).")
def bench_speed(config_paths: tuple[str, ...], algorithm: str | None, backend: str,
                solver_dir: str, seeds: int, repeats: int) -> None:
    """× real time of whole landings (setup included) per CPU second and per wall second,
    the scenarios interleaved run by run so that their figures share the machine's load."""
    with click.progressbar(length=len(config_paths) * seeds * repeats, label="landings",
                           file=sys.stderr) as bar:
        runs = speed.speed_runs(config_paths, algorithm, backend, seeds, repeats, solver_dir,
                                lambda: bar.update(1))
    click.echo(speed.format_markdown(speed.speed_rows(runs)))


def _target_names() -> tuple[str, ...]:
    from dmpc_codegen.bench.horizon_sweep import PAPER_MAX_N
    return tuple(PAPER_MAX_N)


def _target_start(text: str) -> tuple[str, int]:
    """'distributed=5800' ──► (target key, first horizon)."""
    key, _, number = (part.strip() for part in text.partition("="))
    if key not in _target_names():
        raise ValueError(f"unknown target {key!r}; valid targets are: "
                         f"{', '.join(_target_names())}")
    if not number.isdigit() or int(number) < 2:
        raise ValueError("expected KEY=N with an integer N >= 2")
    return key, int(number)


def _starts(pairs: tuple[tuple[str, int], ...]) -> dict[str, int]:
    starts = dict(pairs)
    if len(starts) < len(pairs):
        repeated = next(key for key, _ in pairs if [k for k, _ in pairs].count(key) > 1)
        raise ListError(f"target {repeated!r} given twice", param_hint="--start")
    return starts


def _targets_of(algorithms: list[str], targets: tuple[str, ...]) -> None:
    """A --targets key no algorithm of --algorithms has would sweep nothing: refused."""
    from dmpc_codegen.bench.horizon_evaluation import targets_for

    swept = {target.key for target in targets_for(algorithms)}
    missing = [key for key in targets if key not in swept]
    if missing:
        raise click.BadParameter(f"target {missing[0]!r} is not one of --algorithms "
                                 f"{','.join(algorithms)} (theirs: {', '.join(sorted(swept))})",
                                 param_hint="--targets")


@bench.command("horizon")
@click.option("--config", "config_path", default="configs/scenarios/nominal.yaml",
              show_default=True, help="Scenario YAML of the timed landings.")
@click.option("--algorithms", default="centralized,distributed,cascade", show_default=True,
              type=ALGORITHM_LIST, help="Comma-separated algorithms.")
@click.option("--backend", type=click.Choice(BACKENDS), default="python",
              show_default=True, help="Backend of the sparse formulation.")
@click.option("--rate", type=FiniteFloatRange(min=0, min_open=True), default=20.0,
              show_default=True, help="Update rate (Hz): the deadline is 1/rate.")
@click.option("--iterations", type=click.IntRange(min=1), default=100, show_default=True,
              help="Consecutive iterations timed after the warm-up.")
@click.option("--warmup", type=click.IntRange(min=0), default=10, show_default=True)
@click.option("--baseline", type=click.Choice(["condensed", "none"]), default="condensed",
              show_default=True, help="The paper's condensed formulation, run side by side.")
@click.option("--max-n", type=click.IntRange(min=2), default=20000, show_default=True,
              help="Largest horizon tried (sparse).")
@click.option("--baseline-max-n", type=click.IntRange(min=2), default=3000, show_default=True)
@click.option("--baseline-budget", "baseline_budget_s", type=FiniteFloatRange(min=0),
              default=900.0, show_default=True,
              help="Seconds per target after which the condensed sweep stops bisecting.")
@click.option("--tolerance", type=FiniteFloatRange(min=0), default=0.02, show_default=True,
              help="Bisection stops at this relative bracket width.")
@click.option("--warm-start", "warm_start", type=click.Choice(["previous", "shifted", "both"]),
              default="both", show_default=True,
              help="Sparse warm start: OSQP's plain one (the previous iterate as is), "
              "shifted along the horizon (what the agents run: solver.shift_warm_start), "
              "or both side by side.")
@click.option("--clock", type=click.Choice(["wall", "cpu"]), default="wall", show_default=True,
              help="Time the criterion by wall clock (the paper), or by the CPU time of the "
                   "UAV's QP solves (the solving threads': a shared machine's other "
                   "processes left out; the agent's work outside the solves too).")
@click.option("--start", "starts", default="", metavar="KEY=N,...",
              type=CommaList("target start", item=_target_start, empty=True),
              help="First horizon of a target's sparse sweep (keys centralized, distributed, "
                   "cascade_inner, cascade_outer), e.g. a previous run's maximum: the next "
                   "probe doubles it [default: 50 for every target].")
@click.option("--targets", default="", metavar="KEY,...",
              type=CommaList("target", _target_names, empty=True),
              help="Sweep only these targets (keys as --start's) [default: every target "
                   "of --algorithms].")
@click.option("--solver-dir", default=None, help="Where --backend compiled generates solvers "
              "[default: OUT/generated].")
@click.option("--out", "out_dir", default="runs/bench-horizon", show_default=True,
              type=click.Path(file_okay=False))
@click.option("--quick", is_flag=True, help="Tiny horizons, few iterations (smoke test).")
def bench_horizon(config_path, algorithms, backend, rate, iterations, warmup, baseline, max_n,
                  baseline_max_n, baseline_budget_s, tolerance, warm_start, clock, starts,
                  targets, solver_dir, out_dir, quick):
    """Largest N meeting the paper's 20 Hz criterion, per algorithm, vs the condensed form."""
    import dataclasses
    import shlex
    import sys
    from pathlib import Path

    from dmpc_codegen.bench.horizon import (HorizonSettings, quick_settings, run_benchmark,
                                            write_outputs)

    _targets_of(algorithms, targets)
    starts = _starts(starts)
    config = load_config(config_path)
    if quick:
        settings = dataclasses.replace(quick_settings(rate), starts=starts, clock=clock,
                                       targets=targets)
    else:
        settings = HorizonSettings(rate=rate, iterations=iterations, warmup=warmup, max_n=max_n,
                                   baseline_max_n=baseline_max_n, tolerance=tolerance,
                                   baseline_budget_s=baseline_budget_s, starts=starts,
                                   clock=clock, targets=targets)
    solver_dir = solver_dir or str(Path(out_dir) / "generated")
    with click.progressbar(length=1, label="bench horizon (sweeps)", file=sys.stderr,
                           show_pos=True) as bar:
        def report(line: str) -> None:
            click.echo(f"  {line}", err=True)

        def advance(done: int, total: int) -> None:
            bar.length = total
            bar.update(done - bar.pos)
        data = run_benchmark(config, algorithms, backend, None if baseline == "none" else baseline,
                             settings, quick, solver_dir,
                             ("previous", "shifted") if warm_start == "both" else (warm_start,),
                             report, advance)
    command = "dmpc-codegen " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    paths = write_outputs(data, out_dir, command)
    click.echo(Path(paths["table"]).read_text())
    click.echo(f"wrote {', '.join(paths.values())}", err=True)


@bench.command("campaign")
@click.option("--spec", "spec_path", default="configs/campaigns/paper-comms.yaml",
              show_default=True, help="Campaign spec whose first runs are timed.")
@click.option("--runs", type=click.IntRange(min=1), default=24, show_default=True,
              help="Landings per executor (the same ones each time).")
def bench_campaign(spec_path: str, runs: int) -> None:
    """Landings per minute: serial, process pool (1, 2 workers), 2-worker LocalCluster."""
    from dmpc_codegen.bench.campaign_throughput import format_markdown as table
    from dmpc_codegen.bench.campaign_throughput import throughput_rows
    with click.progressbar(length=4, label="executors", file=click.get_text_stream("stderr")) as bar:
        rows = throughput_rows(spec_path, runs, progress=lambda: bar.update(1))
    click.echo(table(rows))


@bench.command("codegen")
@config_option
@click.option("--problems", default="all", show_default=True, metavar="NAMES",
              type=PROBLEM_LIST, help="Comma-separated problem names, or all.")
@click.option("--horizons", default="100,1000", show_default=True, type=HORIZONS,
              help="Comma-separated horizons N (the inner problems' too).")
@click.option("--solves", type=click.IntRange(min=6), default=100, show_default=True,
              help="θ draws solved by both backends per row (the first 5 are not timed).")
@click.option("--solver-dir", "--solvers", "solver_dir", default="runs/bench-codegen/generated",
              show_default=True, type=click.Path(file_okay=False),
              help="Folder the solvers are generated into (reused when up to date).")
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=2, show_default=True,
              help="Parallel compile jobs.")
def bench_codegen(config_path: str, problems: tuple[str, ...], horizons: tuple[int, ...], solves: int,
                  solver_dir: str, jobs: int) -> None:
    """Compiled (generated C) vs interpreted OSQP: median solve time side by side."""
    import time

    from dmpc_codegen.bench import codegen as codegen_bench
    from dmpc_codegen.codegen import generate_solvers

    config = load_config(config_path)
    start = time.perf_counter()
    generate_solvers(config, [(n, h) for h in horizons for n in problems], solver_dir, jobs=jobs,
                     c_test=False, report=lambda line: click.echo(line, err=True))
    click.echo(f"generate + compile: {time.perf_counter() - start:.1f} s", err=True)
    rows = codegen_bench.comparison_rows(problems, horizons, config, solver_dir, solves,
                                         lambda row: click.echo(f"  {row['problem']} N={row['N']}"
                                                                " done", err=True))
    click.echo(codegen_bench.format_markdown(rows))


@bench.command("bandwidth")
@config_option
@click.option("--problems", default="vertical,distributed_uav", show_default=True,
              type=PROBLEM_LIST, help="Comma-separated problem names, or all.")
@click.option("--horizons", default="100,2000", show_default=True, type=HORIZONS,
              help="Comma-separated horizons N.")
@click.option("--solves", type=click.IntRange(min=1), default=20, show_default=True,
              help="Cold-started solves per problem, N and precision (interleaved).")
@click.option("--solver-dir", default="runs/bench-bandwidth/solvers", show_default=True,
              type=click.Path(file_okay=False),
              help="Where the double and float solvers are generated (DIR/<precision>/).")
@click.option("--horizon-run", type=click.Path(file_okay=False, exists=True), default=None,
              help="Also bound a `bench horizon --backend compiled` run's targets at their max "
                   "N: its DIR/horizon.json (iterations) and DIR/generated/ (the solvers).")
def bench_bandwidth(config_path: str, problems: tuple[str, ...], horizons: tuple[int, ...], solves: int,
                    solver_dir: str, horizon_run: str | None) -> None:
    """Time per ADMM iteration of generated double and float solvers, side by side, against
    the memory-bandwidth bound (bytes an iteration touches / numpy copy bandwidth)."""
    from pathlib import Path

    from dmpc_codegen.bench import bandwidth

    config = load_config(config_path)
    run = _horizon_run(Path(horizon_run)) if horizon_run else None  # before the timing
    rows = bandwidth.bandwidth_rows(config, problems, horizons, solver_dir, solves,
                                    lambda line: click.echo(line, err=True))
    click.echo(bandwidth.format_markdown(rows))
    if run is not None:
        bounds = bandwidth.horizon_bounds(run, Path(horizon_run) / "generated",
                                          rows["bandwidths"], config)
        click.echo("\n" + bandwidth.format_bounds(bounds))


def _horizon_run(folder) -> dict:
    """``--horizon-run DIR``'s horizon.json, read before the bandwidth timing, not after."""
    import json

    path = folder / "horizon.json"
    try:
        run = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise DmpcError(f"--horizon-run: cannot read {path} (a `bench horizon` run's "
                        f"folder?): {getattr(exc, 'strerror', None) or exc}") from None
    if not isinstance(run, dict) or not (folder / "generated").is_dir():
        raise DmpcError(f"--horizon-run: {folder} is not a `bench horizon --backend compiled` "
                        f"run (needs horizon.json and generated/)")
    return run


def _load_all(config_paths) -> None:
    """Every scenario loaded (checked) before the first landing, not when its turn comes."""
    for path in config_paths:
        load_config(path)


@bench.command("step")
@click.option("--config", "config_paths", multiple=True, metavar="FILE",
              default=("configs/scenarios/nominal.yaml", "configs/scenarios/sea_state_3.yaml"),
              show_default=True, help="Scenario YAML (its horizons are flown); repeat for several.")
@click.option("--algorithms", default="centralized,distributed,cascade", show_default=True,
              type=ALGORITHM_LIST, help="Comma-separated algorithms.")
@click.option("--backends", default="python,compiled", show_default=True,
              type=BACKEND_LIST, help="Comma-separated backends, side by side.")
@click.option("--landings", type=click.IntRange(min=1), default=20, show_default=True,
              help="Landings per scenario, algorithm and backend (seeds 0..L-1).")
@click.option("--solver-dir", "--solvers", "solver_dir", default="runs/bench-step/solvers",
              show_default=True, type=click.Path(file_okay=False),
              help="Root of the compiled solver sets (ROOT/<set key>/, reused when current).")
def bench_step(config_paths: tuple[str, ...], algorithms: list[str], backends: tuple[str, ...],
               landings: int, solver_dir: str) -> None:
    """UAV and USV step time (median / p99 / max, step 0 apart) over landings at the
    scenarios' own horizons, per algorithm and backend, runs interleaved."""
    from dmpc_codegen.bench import step_times

    total = len(config_paths) * len(algorithms) * len(backends) * landings
    with click.progressbar(length=total, label="landings", file=sys.stderr) as bar:
        runs = step_times.step_runs(config_paths, algorithms, backends, landings, solver_dir,
                                    lambda: bar.update(1), lambda line: click.echo(line, err=True))
    click.echo(step_times.format_markdown(step_times.step_rows(runs)))


@bench.command("replay")
@click.option("--config", "config_paths", multiple=True, metavar="FILE",
              default=("configs/scenarios/nominal.yaml", "configs/scenarios/sea_state_3.yaml"),
              show_default=True, help="Scenario YAML whose landings are recorded; repeatable.")
@click.option("--algorithm", type=click.Choice(ALGORITHMS), default=None,
              help="Override the scenarios' algorithm.")
@click.option("--problem", type=click.Choice(PROBLEM_NAMES), default="vertical",
              show_default=True, help="The problem whose solves are replayed.")
@click.option("--seeds", type=click.IntRange(min=1), default=3, show_default=True,
              help="Landings recorded per scenario (seeds 0..K-1).")
@click.option("--variant", "variants", multiple=True, metavar="LABEL:KEY=VALUE,...",
              help="An entry of solver.problems.<problem> (e.g. 'rho 1:rho=1.0', "
                   "'piqp:backend=piqp'), or precision=double|float for a generated C "
                   "solver of that precision; repeatable, the first is the ratios' reference "
                   "[default: the vertical levers, 'default:' first].")
@click.option("--solver-dir", default="runs/bench-replay/solvers", show_default=True,
              type=click.Path(file_okay=False),
              help="Where compiled variants are generated (DIR/<variant>/<key>/, reused).")
def bench_replay(config_paths, algorithm, problem, seeds, variants, solver_dir) -> None:
    """One problem's closed-loop solves replayed through solver variants side by side:
    iterations, time, × the first variant and the first input's error."""
    from dmpc_codegen.bench import problem_replay

    chosen = [problem_replay.parse_variant(v)
              for v in (variants or problem_replay.VERTICAL_VARIANTS)]
    _load_all(config_paths)
    with click.progressbar(length=len(config_paths) * seeds, label="landings",
                           file=sys.stderr) as bar:
        rows = problem_replay.replay_rows(config_paths, algorithm, problem, seeds, chosen,
                                          lambda: bar.update(1), solver_dir)
    click.echo(problem_replay.format_markdown(rows))


def _sea_states() -> tuple[int, ...]:
    from dmpc_codegen.bench.deck_prediction import SEA_STATES
    return tuple(SEA_STATES)


def _predictor_methods() -> tuple[str, ...]:
    from dmpc_codegen.bench.deck_prediction import METHODS
    return tuple(METHODS)


@bench.command("deck-prediction")
@click.option("--config", "config_path", default="configs/scenarios/calm_quadrotor_rtk.yaml",
              show_default=True, help="Base YAML (boat course, deck sensor, landing."
                                      "deck_predictor); the sea is set per sea state.")
@click.option("--sea-states", default="1,2,3,4,5", show_default=True,
              type=CommaList("sea state", _sea_states, item=integer),
              help="Comma-separated sea states (1–5).")
@click.option("--seeds", type=click.IntRange(min=1), default=3, show_default=True,
              help="Runs per sea state (world seeds 0..K-1).")
@click.option("--duration", "duration_s", type=FiniteFloatRange(min=1.0), default=180.0,
              show_default=True, help="Seconds of deck motion per run.")
@click.option("--start", "start_s", type=FiniteFloatRange(min=0.0), default=60.0,
              show_default=True, help="First forecast scored (s; after the warm-up).")
@click.option("--every", "every_s", type=FiniteFloatRange(min=0.0, min_open=True), default=0.5,
              show_default=True, help="Seconds between scored forecasts.")
@click.option("--methods", default="regression,oscillators", show_default=True,
              type=CommaList("method", _predictor_methods),
              help="Comma-separated landing.deck_predictor.method values, side by side.")
@click.option("--cost-seconds", type=FiniteFloatRange(min=0.0), default=60.0,
              show_default=True, help="Seconds of sea state 4 (or the first state given) over "
                                      "which each method's per-step cost is timed (0: skip).")
def bench_deck_prediction(config_path: str, sea_states: tuple[int, ...], seeds: int,
                          duration_s: float, start_s: float, every_s: float,
                          methods: tuple[str, ...], cost_seconds: float) -> None:
    """RMS error of the USV's deck prediction (pad height, vertical speed, tilt) 0.5–5 s
    ahead per sea state: each method / naive "deck holds" (linear oracle); the bands'
    calibration; and each method's per-step cost (update + forecast: median, p99, max)."""
    from dmpc_codegen.sim.simulator import single_threaded_blas

    with single_threaded_blas():  # as in a simulating process; timed so
        _deck_prediction(config_path, sea_states, seeds, duration_s, start_s, every_s,
                         methods, cost_seconds)


def _deck_prediction(config_path: str, sea_states: tuple[int, ...], seeds: int, duration_s: float,
                     start_s: float, every_s: float, methods: tuple[str, ...],
                     cost_seconds: float) -> None:
    from dmpc_codegen.agents.deck import forecast_horizon
    from dmpc_codegen.bench import deck_prediction as deck

    if start_s >= duration_s:
        raise click.BadParameter(f"must be below --duration ({duration_s:g}), got {start_s:g}",
                                 param_hint="--start")
    config = load_config(config_path)
    results = {}
    with click.progressbar(length=len(sea_states) * seeds, label="predicting",
                           file=sys.stderr) as bar:
        for state in sea_states:
            results[state] = deck.sea_state_errors(config, state, seeds, duration_s, start_s,
                                                   every_s, lambda: bar.update(1), methods)
    click.echo(deck.format_table(results))
    click.echo()
    click.echo(deck.target_summary(results))
    state = 4 if 4 in sea_states else sea_states[0]
    click.echo()
    click.echo(deck.format_calibration(results[state], state))
    if cost_seconds > 0:
        horizon = forecast_horizon(config, config.algorithm)
        variants = {name: settings for name, settings in deck.COST_VARIANTS.items()
                    if settings["method"] in methods}
        costs = {name: deck.step_costs(config, settings, state, cost_seconds, horizon)
                 for name, settings in variants.items()}
        click.echo()
        click.echo(deck.format_costs(costs, state, cost_seconds, horizon))
