"""Dotted key paths (``"comms.dropouts[0].start_s"``) set on a copy of plain config data.

Data in, data out: :meth:`~.root.Config.with_overrides` validates the result."""

from __future__ import annotations

import copy
import re
from typing import Any

import numpy as np
from pydantic import BaseModel

from ..errors import ConfigError

_PATH = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*|\[\d+\])*")
_PART = re.compile(r"([A-Za-z_]\w*)|\[(\d+)\]")


def apply_overrides(data: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """A deep copy of ``data`` with every ``"a.b[0].c": value`` of ``overrides`` set."""
    data = copy.deepcopy(data)
    for path, value in overrides.items():
        _set(data, path, _plain(value))
    return data


def parse_path(path: str) -> list[str | int]:
    """``"comms.dropouts[0].start_s"`` ──► ``["comms", "dropouts", 0, "start_s"]``."""
    if not _PATH.fullmatch(path):
        raise ConfigError(f"{path}: not a key path (write e.g. comms.dropouts[0].start_s)")
    return [key if key else int(index) for key, index in _PART.findall(path)]


def _set(data: dict[str, Any], path: str, value: Any) -> None:
    parts = parse_path(path)
    node: Any = data
    for depth, part in enumerate(parts[:-1]):
        node = _child(node, part, path, parts[:depth + 1])
    last = parts[-1]
    if isinstance(last, int):
        _check_index(node, last, path)
    elif not isinstance(node, dict):
        raise ConfigError(f"{path}: {_shown(parts[:-1])} is not a mapping")
    node[last] = value  # an unknown key is reported by validation, with the valid keys


def _child(node: Any, part: str | int, path: str, walked: list) -> Any:
    if isinstance(part, int):
        _check_index(node, part, path)
        return node[part]
    if not isinstance(node, dict):
        raise ConfigError(f"{path}: {_shown(walked[:-1])} is not a mapping")
    # An unknown key is kept so that validation names it, with the valid keys.
    return node.setdefault(part, {})


def _check_index(node: Any, index: int, path: str) -> None:
    if not isinstance(node, list):
        raise ConfigError(f"{path}: not a list, cannot take element [{index}]")
    if index >= len(node):
        raise ConfigError(f"{path}: index [{index}] out of range (the list has {len(node)} "
                          "entries)")


def _shown(parts: list) -> str:
    return "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in parts).lstrip(".")


def _plain(value: Any) -> Any:
    """Models as their data, NumPy scalars and arrays as Python numbers and lists (strict
    types refuse np.int64); tuples stay tuples (the schema accepts both)."""
    if isinstance(value, BaseModel):
        return value.model_dump()
    if isinstance(value, (np.generic, np.ndarray)):
        return value.tolist()
    return value
