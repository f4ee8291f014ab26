"""``dmpc-codegen schema``: the JSON Schema of config files (completion in YAML editors)."""

from __future__ import annotations

import json

import click

from dmpc_codegen.config import json_schema


@click.command()
def schema() -> None:
    """Print the JSON Schema of a config file (every key, its type, bounds and meaning).

    Save it (dmpc-codegen schema > config.schema.json) and start a YAML file with
    '# yaml-language-server: $schema=config.schema.json' for completion and checks in
    editors that use yaml-language-server (VS Code's YAML extension, Neovim, Helix, ...).
    """
    click.echo(json.dumps(json_schema(), indent=2, ensure_ascii=False))
