"""``dmpc-codegen check``: validate a config and show what it resolves to."""

from __future__ import annotations

import click
import yaml

from dmpc_codegen.config import load_config
from dmpc_codegen.problems import PROBLEM_NAMES, build_problem, default_horizon


@click.command()
@click.argument("config_file")
@click.option("--no-sizes", is_flag=True, help="Skip building the QPs to report their sizes.")
def check(config_file: str, no_sizes: bool) -> None:
    """Validate CONFIG_FILE, print its resolved values and each problem's QP size."""
    config = load_config(config_file)
    click.echo(f"# {config_file}: valid")
    click.echo(yaml.safe_dump(config.to_dict(), sort_keys=False, default_flow_style=None))
    if no_sizes:
        return
    click.echo(f"{'problem':<16} {'N':>6} {'variables':>10} {'constraints':>12} "
               f"{'nnz(P)+nnz(A)':>14} {'theta':>7}")
    for name, horizon in configured_problems(config):
        dims = build_problem(name, config, horizon).dimensions()
        click.echo(f"{name:<16} {horizon:>6} {dims['n']:>10} {dims['m']:>12} "
                   f"{dims['nnz_P'] + dims['nnz_A']:>14} {dims['n_theta']:>7}")


def configured_problems(config) -> list[tuple[str, int]]:
    """Every (problem, N) the config's algorithms use, the cascade's outer horizon included."""
    pairs = [(name, default_horizon(name, config)) for name in PROBLEM_NAMES]
    outer = config.outer_horizon
    if outer and outer != config.horizon:
        pairs += [(name, outer) for name in ("distributed_uav", "distributed_usv", "vertical")]
    return pairs
