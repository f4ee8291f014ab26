"""The registry of keys added later (config/later.py): complete, and each key at its default
left out of what it says — a comparison with an older record, the QP hash, every dump."""

import hashlib
import json
import typing
from pathlib import Path

import pytest
from pydantic import BaseModel, create_model

from dmpc_codegen.campaign.runner import base_digest
from dmpc_codegen.config import PROBLEM_SECTIONS, Config, as_recorded, config_hash, load_config
from dmpc_codegen.config.later import (DUMPS, LATER_KEYS, QP_HASH, RECORDS, later_key,
                                       without_later_keys)
from dmpc_codegen.errors import ConfigError

DATA = Path(__file__).parent / "data"
ORIGINAL_KEYS = set((DATA / "config_keys_b23b0c1.txt").read_text().split())
"""Every key of the schema at b23b0c1, when campaign folders began recording their config."""
KNOWN_KEYS = set((DATA / "config_keys_at_the_registry.txt").read_text().split())
"""Every key of the schema when LATER_KEYS was written (from the history since b23b0c1)."""
PROBLEMS = ("centralized", "vertical", "distributed_uav", "distributed_usv", "inner_h",
            "inner_b", "inner_v")
ENTRIES = Config.from_data({"solver": {"problems": {p: {"eps_abs": 1e-3} for p in PROBLEMS}}})
"""The defaults with each problem entry set, so that the entries' keys are there."""
BASE = ENTRIES.with_overrides({"estimation.disturbance": "on", "landing.deck": "predicted"})
"""Every section present, and what the later keys' own rules need."""
NEEDS: dict[str, dict] = {
    "landing.go_around_distance_m": {"landing.commit_distance_m": 0.2},
    "landing.off_centre": {"landing.commit_distance_m": 0.2, "landing.go_around_distance_m": 0.3},
    "landing.centre_wait_s": {"landing.commit_distance_m": 0.2}}
"""A later key whose rule needs another key set to be set off its default: key ──► overrides
set with it (``"landing.b_m": {"landing.a_m": 0.2}``)."""


def at_defaults(path: tuple[str, ...]) -> Config:
    """A config with the key at ``path`` present and every later key at its default."""
    return ENTRIES if path[:2] == ("solver", "problems") and len(path) > 3 else Config.from_data({})


def _models(annotation):
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        yield annotation
    for argument in typing.get_args(annotation):
        yield from _models(argument)


def schema_keys(model: type[BaseModel], prefix: tuple[str, ...] = ()):
    """Every key path of ``model``'s schema, through optional and nested sections."""
    for name, field in model.model_fields.items():
        yield (*prefix, name)
        for inner in _models(field.annotation):
            yield from schema_keys(inner, (*prefix, name))


def unregistered(model: type[BaseModel]) -> list[str]:
    """Keys neither in the schema when the registry was written nor registered, themselves
    or a section added since (a key added to an older section is a line of its own: a
    record of that section without it would not match)."""
    def covered(path):
        return any(later_key(path[:n]) and (n == len(path) or ".".join(path[:n]) not in KNOWN_KEYS)
                   for n in range(1, len(path) + 1))
    return sorted(".".join(path) for path in set(schema_keys(model))
                  if ".".join(path) not in KNOWN_KEYS and not covered(path))


def test_the_registry_covers_every_key_added_between_b23b0c1_and_its_writing():
    """Keys that arrived with a section (world.sea's) are covered by the section's line."""
    missing = [key for key in KNOWN_KEYS - ORIGINAL_KEYS
               if not any(later_key(tuple(key.split("."))[:n])
                          for n in range(1, key.count(".") + 2))]
    assert missing == []


SCHEMA = sorted(set(schema_keys(Config)))
REGISTERED = [(entry, path) for entry in LATER_KEYS for path in SCHEMA
              if later_key(path) is entry]


def test_every_key_added_since_the_registry_was_written_is_registered():
    assert unregistered(Config) == []


def test_a_key_added_to_a_section_but_not_registered_is_reported():
    landing = create_model("Landing", __base__=type(BASE.landing), brand_new_key=(float, 1.0))
    model = create_model("Later", __base__=Config, landing=(landing, landing()))
    assert unregistered(model) == ["landing.brand_new_key"]


def test_every_registered_line_names_keys_of_the_schema_once():
    named = {entry for entry, _ in REGISTERED}
    assert [e.path for e in LATER_KEYS if e not in named] == []
    assert len({e.path for e in LATER_KEYS}) == len(LATER_KEYS)
    # Each path is one entry's: later_key would silently answer the first of two.
    for path in SCHEMA:
        matching = [e for e in LATER_KEYS
                    if len(e.path.split(".")) == len(path)
                    and all(p in ("*", k) for p, k in zip(e.path.split("."), path))]
        assert len(matching) <= 1, (path, matching)


def _get(data: dict, path: tuple[str, ...]):
    for key in path:
        if not isinstance(data, dict) or key not in data:
            return "absent"
        data = data[key]
    return data


def _without(data: dict, path: tuple[str, ...]) -> dict:
    data = json.loads(json.dumps(data))
    inner = data
    for key in path[:-1]:
        inner = inner[key]
    inner.pop(path[-1], None)
    return data


def _hashed(config: Config) -> dict:
    return {k: v for k, v in without_later_keys(config, QP_HASH).items() if k in PROBLEM_SECTIONS}


@pytest.mark.parametrize("entry, path", REGISTERED, ids=[".".join(p) for _, p in REGISTERED])
def test_a_registered_key_at_its_default_is_left_out_of_what_its_line_says(entry, path):
    config = at_defaults(path)
    record = _without(config.to_dict(), path)  # what code before the key existed recorded
    assert base_digest(as_recorded(config, record)) == base_digest(record)
    hashed = _hashed(config)
    assert config_hash(config) == hashlib.sha256(
        json.dumps(hashed, sort_keys=True).encode()).hexdigest()
    if entry.left_out >= QP_HASH and path[0] in PROBLEM_SECTIONS:
        assert _get(hashed, path) == "absent"
    elif path[0] in PROBLEM_SECTIONS:
        assert _get(hashed, path) != "absent"
    assert (_get(config.to_dict(), path) == "absent") == (entry.left_out >= DUMPS)


def _candidates(annotation, default):
    """Values to try for a key off its default (the first the config accepts is used)."""
    if isinstance(default, bool):
        return [not default]
    choices = [a for a in typing.get_args(annotation) if isinstance(a, (str, bool))]
    for inner in typing.get_args(annotation):
        choices += [a for a in typing.get_args(inner) if isinstance(a, str)]
    if choices:
        return [c for c in choices if c != default]
    if isinstance(default, (int, float)) and not isinstance(default, bool):
        return [v for v in (default * 2, default + 1, default / 2, 0.5, 2.0, 0.1) if v != default]
    if isinstance(default, list):
        return [[v * 2 + 1 for v in default], default[:-1], default + default[-1:]]
    return [1e-4, 0.5, 2, 5.0, 20.0, True]


class NoValue(AssertionError):
    """No value off the key's default (and its current value) was accepted."""


def off_default(config: Config, path: tuple[str, ...]) -> Config:
    """``config`` with the key at ``path`` set off its default (a section: one of its keys)."""
    model = config
    for key in path[:-1]:
        model = getattr(model, key)
    field = type(model).model_fields[path[-1]]
    value = getattr(model, path[-1])
    if isinstance(value, BaseModel):  # a section (BASE sets every problem entry)
        for name in type(value).model_fields:
            try:
                return off_default(config, (*path, name))
            except (ConfigError, NoValue):
                continue
        raise NoValue(f"{'.'.join(path)}: no key of the section could be set")
    current = _get(json.loads(json.dumps(config.to_dict())), path)
    default = json.loads(json.dumps(field.get_default(call_default_factory=True)))
    for candidate in _candidates(field.annotation, None if current == "absent" else current):
        if candidate == default:
            continue
        try:
            return config.with_overrides({".".join(path): candidate})
        except ConfigError:
            continue
    raise NoValue(f"{'.'.join(path)}: no value off its default was accepted")


@pytest.mark.parametrize("entry, path", REGISTERED, ids=[".".join(p) for _, p in REGISTERED])
def test_a_registered_key_off_its_default_is_a_change_everywhere(entry, path):
    unchanged = BASE.with_overrides(NEEDS.get(".".join(path), {}))
    changed = off_default(unchanged, path)
    # A record that lacks the key does not describe a config that sets it.
    record = _without(unchanged.to_dict(), path)
    assert base_digest(as_recorded(changed, record)) != base_digest(record)
    if path[0] in PROBLEM_SECTIONS:
        assert config_hash(changed) != config_hash(unchanged)
    assert changed.to_dict() != unchanged.to_dict()


def test_configs_recorded_by_older_code_are_the_config_this_code_flies():
    """campaign.json base configs of the defaults, as code of six commits from b23b0c1 on
    wrote them: at the keys' defaults, a resume finds the same base digest."""
    now = Config.from_data({})
    for commit, recorded in json.loads((DATA / "default_configs_of_older_code.json")
                                       .read_text()).items():
        assert base_digest(as_recorded(now, recorded)) == base_digest(recorded), commit


def test_the_paper_default_keeps_the_qp_hash_its_generated_solvers_were_made_with():
    """f40b0421…: the hash of configs/paper.yaml before any later key existed (3d5e2b7);
    generated/ and campaign solver folders are named by it."""
    paper = "f40b0421cf795b6d7668e23eb5abe6fdc4f9f4f137c5e86448ab366f767b3b88"
    assert config_hash(load_config("configs/paper.yaml")) == paper
    assert config_hash(Config.from_data({})) == paper


def test_only_registered_keys_are_dropped_from_a_record_comparison():
    """A key a record lacks that is not a later key stays: the record is of another config."""
    record = _without(BASE.to_dict(), ("safety", "d_s"))
    assert "d_s" in as_recorded(BASE, record)["safety"]
    assert RECORDS < QP_HASH < DUMPS
