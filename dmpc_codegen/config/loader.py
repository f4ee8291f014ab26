"""Reading: file bytes ──► YAML (1.2 floats, no duplicate keys) ──► merged dict (``extends:``).

Plain data only; :meth:`~.root.Config.from_data` validates it."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from ..errors import ConfigError


class ConfigLoader(yaml.SafeLoader):
    """PyYAML's safe loader with YAML 1.2 floats (``1e7``) and duplicate keys refused."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            line = key_node.start_mark.line + 1
            if key in seen:
                raise ConfigError(f"line {line}: duplicate key {key!r} (first at line "
                                  f"{seen[key]})")
            seen[key] = line
        return super().construct_mapping(node, deep=deep)


# Numbers as YAML 1.2 (core schema) reads them. PyYAML's YAML 1.1 resolvers need a dot and a
# signed exponent for floats (1e7 would be a string) and silently read 12:30 as 750, 0x10 as
# 16 and 1_00 as 100; those stay strings here, so the schema refuses them by name.
# Booleans likewise: YAML 1.1 reads yes/no/on/off as booleans, YAML 1.2 only true/false (so
# ``estimation: {disturbance: on}`` is the word the schema expects).
_YAML11_SCALARS = ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float", "tag:yaml.org,2002:bool")
ConfigLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag not in _YAML11_SCALARS]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
ConfigLoader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"),
    list("tTfF"))
ConfigLoader.add_implicit_resolver(
    "tag:yaml.org,2002:int", re.compile(r"^[-+]?[0-9]+$"), list("-+0123456789"))
ConfigLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
               r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
    list("-+0123456789."))


def load_data(path: Path) -> dict[str, Any]:
    """The data of the YAML file ``path`` with its ``extends:`` chain merged in (not validated)."""
    return _load_merged(path, ())


def read_yaml(path: Path) -> dict[str, Any]:
    """The top-level mapping of the YAML file ``path`` (one-line ConfigError otherwise)."""
    data = parse_yaml(_read_text(path))
    if data is None:
        # An empty file is more likely a truncated one than a request for the defaults.
        raise ConfigError("the file is empty; write {} (or extends: paper.yaml) to run with "
                          "the paper's defaults")
    if not isinstance(data, dict):
        raise ConfigError(f"the top level must be a mapping, got {type(data).__name__}")
    return data


def parse_yaml(text: str) -> Any:
    """YAML text as the config files are read (1.2 numbers, duplicate keys refused), with a
    one-line ConfigError naming the line of a syntax error."""
    try:
        return yaml.load(text, Loader=ConfigLoader)  # a SafeLoader subclass: no objects
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        problem = " ".join(str(exc.problem).split())
        raise ConfigError(f"YAML syntax error at line {mark.line + 1}, column "
                          f"{mark.column + 1}: {problem}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"YAML error: {' '.join(str(exc).split())}") from None


def _read_text(path: Path) -> str:
    if not path.exists():
        raise ConfigError("no such file")
    if not path.is_file():
        raise ConfigError("not a file")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"cannot read: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"not a YAML text file (byte {exc.start} is not UTF-8)") from None
    if "\x00" in text:
        raise ConfigError(f"not a YAML text file (NUL byte at offset {text.index(chr(0))})")
    return text


def _load_merged(path: Path, chain: tuple[Path, ...]) -> dict[str, Any]:
    resolved = path.resolve()
    if resolved in chain:
        raise ConfigError(f"extends: cycle through {path}")
    data = read_yaml(path)
    base = data.pop("extends", None)
    if base is None:
        return data
    if not isinstance(base, str):
        raise ConfigError(f"extends: must be a file path, got {base!r}")
    base_path = Path(base) if Path(base).is_absolute() else path.parent / base
    try:
        base_data = _load_merged(base_path, chain + (resolved,))
    except ConfigError as exc:
        raise ConfigError(f"extends: {base_path}: {exc}") from None
    return merge(base_data, data)


def merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """Key-by-key override: nested mappings merge, everything else replaces."""
    merged = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = merge(merged[key], value)
        else:
            merged[key] = value
    return merged
