"""``dmpc-codegen bench``: benchmarks that print tables."""

from __future__ import annotations

import click

from dmpc_codegen.bench.qp_scaling import format_markdown, scaling_table
from dmpc_codegen.config import load_config
from dmpc_codegen.problems import PROBLEM_NAMES

from .common import config_option, int_list


@click.group()
def bench() -> None:
    """Benchmarks (each prints a markdown table)."""


@bench.command("qp")
@config_option
@click.option("--problems", default=",".join(PROBLEM_NAMES), show_default=True,
              help="Comma-separated problem names.")
@click.option("--horizons", default="100,1000,5000", show_default=True, callback=int_list,
              help="Comma-separated horizons N.")
@click.option("--backend", type=click.Choice(["python", "compiled"]), default="python",
              show_default=True)
def bench_qp(config_path: str, problems: str, horizons: list[int], backend: str) -> None:
    """QP size, build time and median solve time per problem and horizon."""
    config = load_config(config_path)
    names = [n.strip() for n in problems.split(",") if n.strip()]
    total = len(names) * len(horizons)
    with click.progressbar(length=total, label="solving", file=click.get_text_stream("stderr")) as bar:
        rows = scaling_table(names, horizons, config, backend, progress=lambda row: bar.update(1))
    click.echo(format_markdown(rows))
