"""Validated run configuration: YAML ──► frozen pydantic models with the paper's defaults.

One schema serves every use: ``configs/paper.yaml`` holds the paper's parameters, and a
scenario file is the same schema, optionally starting from a base file with ``extends:``.
Unknown keys, wrong types and impossible values raise :class:`ConfigError` whose message
starts with the key path (``safety.d_s: must be greater than safety.d_l (1.0), got 0.5``).
A validated config never changes: derive another with ``config.with_overrides({...})``.

Modules, by role:

- ``fields``    the strict frozen base model, bounds (:class:`Range`, :class:`Length`), limits
- ``vehicles``  sections ``uav`` (``uav.vertical``) and ``usv``
- ``problem``   sections ``cost``, ``inner``, ``safety``, ``solver`` (they shape the QPs)
- ``scenario``  sections ``initial`` and ``comms``
- ``world``     section ``world`` (the simulated world's physics)
- ``root``      :class:`Config`: top-level keys, the sections, rules across sections, hash;
                ``Config.from_data`` validates data, ``load_config`` reads and validates a file
- ``loader``    YAML reading (1.2 floats, duplicate keys, binary files) and ``extends:``, to data
- ``messages``  pydantic errors ──► one-line ``path.to.key: message``
- ``overrides`` ``with_overrides`` key paths set on data; ``jsonschema``: ``dmpc-codegen schema``
- ``later``     the one registry of keys added since campaigns and solvers were first recorded
                (``LATER_KEYS``): what each at its default leaves out; ``as_recorded``

Imports run one way: ``root`` ──► ``loader``, ``overrides``, ``messages`` (plain data and
errors, no models) and the section modules.

Adding keys to a section is a change of its module and one line appended to
``later.LATER_KEYS`` (what the key at its default leaves out of the hashes). Each field is
an annotated type with a default and a docstring (the docstring is the field's description in the JSON
Schema); a bound is a :class:`Range`, a list is ``vector(n, element)`` or
``sequence(element, most)``; a rule between fields is a ``model_validator(mode="after")``
raising :class:`RuleError` with the dependent key (it also runs on defaults). The
``world:`` section is wired already, so world physics is a change of ``world.py`` only. A
new section elsewhere: a ``ConfigModel`` in a module of its role plus one field in
:class:`Config` (``root.py``); add it to ``PROBLEM_SECTIONS`` when it changes the QPs.
"""

from .fields import MAX_HORIZON, MAX_STEPS, ConfigModel, RuleError
from .jsonschema import json_schema
from .loader import read_yaml
from .later import as_recorded
from .problem import (CostParams, InnerParams, ProblemSolverParams, SafetyParams, SolverParams,
                      TrackingWeights)
from .root import (ALGORITHMS, PROBLEM_SECTIONS, Config, config_from_dict, config_hash,
                   guard_message, load_config, minimum_guard_steps)
from .scenario import CommsParams, Dropout, InitialParams, UAVInitial, USVInitial
from .vehicles import UAVParams, USVParams, VerticalParams
from .world import WorldParams

__all__ = [
    "ALGORITHMS", "MAX_HORIZON", "MAX_STEPS", "PROBLEM_SECTIONS", "CommsParams", "Config",
    "ConfigModel", "CostParams", "Dropout", "InitialParams", "InnerParams", "RuleError",
    "ProblemSolverParams", "SafetyParams", "SolverParams", "TrackingWeights", "UAVInitial", "UAVParams", "USVInitial",
    "USVParams", "VerticalParams", "WorldParams", "as_recorded", "config_from_dict", "config_hash",
    "guard_message", "json_schema", "load_config", "minimum_guard_steps", "read_yaml",
]
