"""``dmpc-codegen generate``: embedded C solvers for the problems of a config."""

from __future__ import annotations

import sys
import time

import click

from dmpc_codegen.agents import required_solvers
from dmpc_codegen.codegen import default_out_dir, generate_solvers
from dmpc_codegen.codegen.build import available_cores
from dmpc_codegen.codegen.cross import TARGETS
from dmpc_codegen.config import ALGORITHMS, Config, load_config
from dmpc_codegen.problems import INNER_PROBLEMS, PROBLEM_NAMES

from .common import EXIT_INTERRUPTED, PROBLEM_LIST, config_option


def algorithm_solvers(algorithm: str, config: Config) -> list[tuple[str, int]]:
    """The (problem, N) pairs the agents of an algorithm ask for (their required_solvers)."""
    return required_solvers(algorithm, config)


def _unique_targets(targets: tuple[str, ...]) -> tuple[str, ...]:
    """Each --target once, in the order given; a repeat is said, not built or printed twice."""
    unique = tuple(dict.fromkeys(targets))
    for triplet in unique:
        if targets.count(triplet) > 1:
            click.echo(f"generate: --target {triplet} given {targets.count(triplet)} times; "
                       "built once", err=True)
    return unique


@click.command()
@config_option
@click.option("--problem", "problems", multiple=True, metavar="NAME|all", type=PROBLEM_LIST,
              help="Problem to generate (repeatable, or comma-separated); default: all. "
                   f"Names: {', '.join(PROBLEM_NAMES)}.")
@click.option("--algorithm", "algorithms", multiple=True,
              type=click.Choice([*ALGORITHMS, "all"]),
              help="Instead of --problem: the solvers an algorithm's agents use, at the config's "
                   "horizon / outer_horizon / inner_horizon (repeatable; all = the field-test "
                   "set).")
@click.option("--horizon", type=int, default=None,
              help="Horizon N of problems (1)-(3) [default: the config's horizon].")
@click.option("--inner-horizon", type=int, default=None,
              help="Horizon of the cascade's inner problems inner_h/b/v "
                   "[default: the config's inner_horizon].")
@click.option("--out", "--solver-dir", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Output folder [default: generated/, or $DMPC_GENERATED_DIR]. Must be new, "
                   "empty or made by generate (it holds the .dmpc-codegen-output marker); "
                   "locked while generate runs.")
@click.option("--float", "use_float", is_flag=True,
              help="Single precision (float) solvers (C real type float, CasADi float).")
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=available_cores(),
              show_default="number of CPUs", help="Parallel compile jobs.")
@click.option("--force", is_flag=True,
              help="Regenerate and rebuild from clean (the build folder is deleted) even when a "
                   "folder's manifest and built files are unchanged.")
@click.option("--parameters", type=click.Choice(["auto", "vectors", "matrices"]),
              default="auto", show_default=True,
              help="OSQP embedded mode; auto = matrices when P depends on theta or adaptive "
                   "rho is on (vectors compiles adaptive rho out), else vectors.")
@click.option("--target", "targets", multiple=True, type=click.Choice(list(TARGETS)),
              help="Also cross-compile each solver's static library and C test program (not "
                   "the Python extension) for this ARM Linux target into "
                   "<folder>/build-<target>/, with a CMake toolchain file written there "
                   "(repeatable; needs the Debian cross compiler gcc-<target>).")
@click.option("--c-test/--no-c-test", default=True, show_default=True,
              help="Link all solvers of the output folder into one C program and run it.")
def generate(config_path: str, problems: tuple[tuple[str, ...], ...], algorithms: tuple[str, ...],
             horizon: int | None,
             inner_horizon: int | None, out_dir: str | None, use_float: bool, jobs: int,
             force: bool, parameters: str, targets: tuple[str, ...], c_test: bool) -> None:
    """Generate, compile and record embedded solvers in OUT/<problem>_N<N>/.

    Each folder holds OSQP's generated workspace and solver, CasADi's C for the map
    theta -> (q, l, u [, P]), a C API (<prefix>solve, e.g. vertical_n100_solve), a CMake
    build (static library, C test program, Python extension) and manifest.json (with the
    size and SHA-256 of each built file).  Builds are offline and deterministic.
    """
    config = load_config(config_path)
    outer_n = config.horizon if horizon is None else horizon
    inner_n = config.inner_horizon if inner_horizon is None else inner_horizon
    # --problem's names (each occurrence a list), or every problem unless --algorithm is given
    names = dict.fromkeys(n for given in problems for n in given) or (
        PROBLEM_NAMES if not algorithms else ())
    requests = [(name, inner_n if name in INNER_PROBLEMS else outer_n) for name in names]
    # Only the algorithms' solver lists need the overridden config (--problem alone does not).
    resolved = (config.with_overrides({"horizon": outer_n, "inner_horizon": inner_n})
                if algorithms else config)
    for algorithm in algorithms:
        for name in (ALGORITHMS if algorithm == "all" else (algorithm,)):
            requests += algorithm_solvers(name, resolved)
    requests = list(dict.fromkeys(requests))
    targets = _unique_targets(targets)
    out = default_out_dir() if out_dir is None else out_dir
    start = time.perf_counter()
    try:
        results = generate_solvers(config, requests, out, use_float=use_float,
                                   parameters=parameters, force=force, jobs=jobs,
                                   c_test=c_test, targets=targets,
                                   report=lambda line: click.echo(line, err=True))
    except KeyboardInterrupt:
        # Running builds were stopped and queued ones dropped; their folders have no
        # manifest, so the next generate rebuilds them (and the compiled backend refuses them).
        click.echo(f"generate: interrupted; unfinished solver folders in {out} have no "
                   "manifest and are rebuilt by the next generate", err=True)
        sys.exit(EXIT_INTERRUPTED)
    wall = time.perf_counter() - start
    click.echo(f"{'folder':<24} {'status':<10} {'files':>6} {'kB':>8} {'generate s':>11} "
               f"{'compile s':>10}")
    for r in results:
        status = "skipped" if r.skipped else "built"
        click.echo(f"{r.folder.name:<24} {status:<10} {r.source_files:>6} "
                   f"{r.source_bytes / 1e3:>8.0f} {r.generate_s:>11.2f} {r.build_s:>10.1f}")
    total_kb = sum(r.source_bytes for r in results) / 1e3
    click.echo(f"{len(results)} solvers in {out}: {total_kb:.0f} kB of sources, "
               f"wall time {wall:.1f} s")
    for triplet in targets:
        click.echo(f"{triplet}: static libraries and C test programs in "
                   f"{out}/<problem>_N<N>/build-{triplet}/ (run a test program here with "
                   f"`{TARGETS[triplet].qemu} -L /usr/{triplet} PROGRAM`)")
