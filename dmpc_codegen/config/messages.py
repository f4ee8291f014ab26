"""pydantic's validation errors ──► the project's one-line ``path.to.key: message``."""

from __future__ import annotations

import math
import re
import typing
from typing import Any

from pydantic import BaseModel, ValidationError

from ..errors import ConfigError
from .fields import RuleError

_TYPE_NAMES = {"float_type": "a number", "int_type": "an integer", "bool_type": "true or false",
               "string_type": "a string", "tuple_type": "a list", "model_type": "a mapping",
               "dict_type": "a mapping"}


def config_error(exc: ValidationError, root: type[BaseModel]) -> ConfigError:
    """The first error of ``exc`` (validating a ``root`` model) as a :class:`ConfigError`."""
    error = exc.errors()[0]
    loc = tuple(error["loc"])
    cause = (error.get("ctx") or {}).get("error")
    if isinstance(cause, RuleError):
        prefix = key_path(loc)
        loc += tuple(cause.key.split("."))
        return ConfigError(f"{key_path(loc)}: "
                           f"{str(cause).replace('{prefix}', prefix + '.' if prefix else '')}")
    return ConfigError(f"{key_path(loc) or 'config'}: {_message(error, root, loc)}")


def key_path(loc: tuple) -> str:
    """``('comms', 'dropouts', 0, 'start_s')`` ──► ``comms.dropouts[0].start_s``."""
    path = ""
    for part in loc:
        path += f"[{part}]" if isinstance(part, int) else f".{part}" if path else str(part)
    return path


def _message(error: dict[str, Any], root: type[BaseModel], loc: tuple) -> str:
    kind, value = error["type"], error["input"]
    if kind == "extra_forbidden":
        message = f"unknown key; valid keys are: {', '.join(model_at(root, loc[:-1]).model_fields)}"
    elif kind == "value_error":  # our Range/Length/ordering checks: already in our words
        message = str(error["ctx"]["error"])
    elif kind == "literal_error":
        allowed = re.findall(r"'([^']*)'", error["ctx"]["expected"])
        message = f"must be one of {', '.join(allowed)}, got {value!r}"
    elif kind in _TYPE_NAMES:
        message = f"must be {_TYPE_NAMES[kind]}{_string_hint(kind, value) or f', got {value!r}'}"
    else:
        message = {"missing": "required key is missing",
                   "finite_number": f"must be finite, got {value}"}.get(
            kind, f"{error['msg']}, got {value!r}")
    return message


def _string_hint(kind: str, value: Any) -> str:
    """For a number written so that YAML reads a string: how to write it."""
    if kind not in ("float_type", "int_type") or not isinstance(value, str):
        return ""
    try:
        number = float(value.strip().replace("_", ""))
    except ValueError:
        return ""
    if not math.isfinite(number):
        return ""
    if kind == "int_type" and number.is_integer():
        return f": {value!r} is a string; write {int(number)}"
    mantissa, exponent = f"{number:e}".split("e")
    mantissa = mantissa.rstrip("0").rstrip(".") if "." in mantissa else mantissa
    mantissa = mantissa if "." in mantissa else mantissa + ".0"
    return f": {value!r} is a string; write {mantissa}e{int(exponent):+d}"


def model_at(root: type[BaseModel], loc: tuple) -> type[BaseModel]:
    """The model class found by following ``loc`` (keys and list indices) from ``root``."""
    current: Any = root
    for part in loc:
        if isinstance(part, int):
            current = _unwrap(typing.get_args(_unwrap(current))[0])
        else:
            current = _unwrap(current.model_fields[part].annotation)
    return current


def _unwrap(tp: Any) -> Any:
    """Annotated[X, ...] and Optional[X] ──► X."""
    while True:
        if typing.get_origin(tp) is typing.Annotated:
            tp = typing.get_args(tp)[0]
        elif type(None) in typing.get_args(tp):
            tp = next(arg for arg in typing.get_args(tp) if arg is not type(None))
        else:
            return tp
