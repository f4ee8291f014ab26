"""A config as a record written before some of its keys existed would hold it."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel
from pydantic_core import to_jsonable_python


def as_recorded(model: BaseModel, recorded: dict[str, Any]) -> dict[str, Any]:
    """``model``'s resolved data without the keys ``recorded`` lacks that are at their
    default: a key added since keeps old results at its default, so a record of the old
    code still describes this config. A lacking key set otherwise stays (a real change)."""
    data = model.model_dump(mode="json")
    kept = {}
    for key, value in data.items():
        if key not in recorded:
            field = type(model).model_fields[key]
            if value == to_jsonable_python(field.get_default(call_default_factory=True)):
                continue
        inner = getattr(model, key)
        if isinstance(inner, BaseModel) and isinstance(recorded.get(key), dict):
            value = as_recorded(inner, recorded[key])
        kept[key] = value
    return kept
