"""``dmpc-codegen check``: validate a config and show what it resolves to."""

from __future__ import annotations

import click
import yaml

from dmpc_codegen.agents import required_solvers
from dmpc_codegen.config import ALGORITHMS, load_config
from dmpc_codegen.problems import PROBLEM_NAMES, build_problem, default_horizon

from .common import DEFAULT_CONFIG, config_file_or_option


@click.command()
@click.argument("config_file", required=False, metavar="[CONFIG_FILE]")
@click.option("--config", "config_path", default=None, metavar="FILE",
              help="YAML config to validate (CONFIG_FILE is an alias) "
                   f"[default: {DEFAULT_CONFIG}].")
@click.option("--no-sizes", is_flag=True, help="Skip building the QPs to report their sizes.")
@click.option("--theta", "theta_problem", type=click.Choice(PROBLEM_NAMES), default=None,
              help="Print this problem's parameter vector layout (field, offset, shape) "
                   "instead of the resolved config.")
@click.option("--horizon", type=click.IntRange(min=2), default=None,
              help="Horizon N of the --theta layout [default: the config's].")
def check(config_file: str | None, config_path: str | None, no_sizes: bool,
          theta_problem: str | None, horizon: int | None) -> None:
    """Validate a config, print its resolved values and each problem's QP size."""
    path = config_file_or_option(config_file, config_path)
    config = load_config(path)
    if theta_problem is not None:
        click.echo(theta_table(config, theta_problem, horizon))
        return
    click.echo(f"# {path}: valid")
    click.echo(yaml.safe_dump(config.to_dict(), sort_keys=False, default_flow_style=None))
    if no_sizes:
        return
    click.echo(f"{'problem':<16} {'N':>6} {'variables':>10} {'constraints':>12} "
               f"{'nnz(P)+nnz(A)':>14} {'theta':>7}")
    for name, n in configured_problems(config):
        dims = build_problem(name, config, n).dimensions()
        click.echo(f"{name:<16} {n:>6} {dims['n']:>10} {dims['m']:>12} "
                   f"{dims['nnz_P'] + dims['nnz_A']:>14} {dims['n_theta']:>7}")


def theta_table(config, problem: str, horizon: int | None = None) -> str:
    """θ of ``problem``: one line per field, in the order the solvers read it."""
    n = horizon or default_horizon(problem, config)
    layout = build_problem(problem, config, n).theta_layout
    lines = [f"# theta of {problem} (N = {n}): {layout.size} numbers, matrices row-major",
             f"{'field':<10} {'offset':>7} {'size':>6}  shape"]
    for f in layout.fields:
        shape = " x ".join(str(s) for s in f.shape)
        lines.append(f"{f.name:<10} {f.offset:>7} {f.size:>6}  {shape}")
    return "\n".join(lines)


def configured_problems(config) -> list[tuple[str, int]]:
    """Every (problem, N) the agents of every algorithm build (their required_solvers)."""
    pairs = {pair for algorithm in ALGORITHMS for pair in required_solvers(algorithm, config)}
    return sorted(pairs, key=lambda pair: (PROBLEM_NAMES.index(pair[0]), pair[1]))
