"""The JSON Schema of a config file (``dmpc-codegen schema``), for editors' completion."""

from __future__ import annotations

from typing import Any

from .root import Config


def json_schema() -> dict[str, Any]:
    """JSON Schema (draft 2020-12) of a YAML config file: :class:`Config` plus ``extends:``."""
    schema = Config.model_json_schema(mode="validation")
    schema["properties"] = {"extends": {
        "type": "string", "title": "Extends",
        "description": "Base config file (relative to this one) whose keys this file "
                       "overrides one by one; nested mappings merge."},
        **schema["properties"]}
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": "dmpc-codegen config", **{k: v for k, v in schema.items() if k != "title"}}
