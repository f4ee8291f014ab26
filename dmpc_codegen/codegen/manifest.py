"""Stage 8: ``manifest.json`` — what a generated folder contains and what it was made from.

No dates and no absolute paths: the manifest is byte-identical when nothing changed.  The
``qp_fingerprint`` hashes the QP itself (P and A patterns and values, θ layout, the serialized
CasADi data map), so a folder is recognised as stale whenever a config change alters the QP;
``config_hash`` (the QP-defining config sections) is recorded as well.  After the build,
``artifacts`` records the size and SHA-256 of every built file (see :mod:`.artifacts`).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import ManifestMismatchError
from .folder import MANIFEST

FORMAT = 2  # 2: built files recorded under "artifacts"

# Keys that must agree for a folder to be reused (generate) or loaded (compiled backend).
_MATCH_KEYS = ("format", "problem", "horizon", "precision", "qp_fingerprint", "solver_settings",
               "templates")


def qp_fingerprint(qp) -> str:
    digest = hashlib.sha256()

    def add(label: str, data) -> None:
        digest.update(label.encode() + b"\0")
        digest.update(data if isinstance(data, bytes) else str(data).encode())
        digest.update(b"\0")

    for label, matrix in (("P", qp.P), ("A", qp.A)):
        add(label + ".shape", tuple(matrix.shape))
        for part in ("indptr", "indices", "data"):
            add(f"{label}.{part}", np.ascontiguousarray(getattr(matrix, part)).astype(
                np.float64 if part == "data" else np.int64).tobytes())
    add("theta", json.dumps(qp.theta_layout.describe(), sort_keys=True))
    add("p_depends_on_theta", bool(qp.p_depends_on_theta))
    add("data_function", qp.data_function.serialize())
    return digest.hexdigest()


def solver_settings(settings) -> dict:
    """OSQP settings as plain JSON data (the keyword arguments of ``OSQP.setup``)."""
    raw = settings.osqp_settings() if hasattr(settings, "osqp_settings") else dict(settings)
    return {key: (value.item() if isinstance(value, np.generic) else value)
            for key, value in sorted(raw.items())}


def make_manifest(qp, settings, *, prefix: str, module: str, precision: str, parameters: str,
                  config_hash: str | None, osqp_version: str, templates_hash: str) -> dict:
    dims = qp.dimensions()
    return {
        "format": FORMAT,
        "problem": qp.name,
        "horizon": int(qp.horizon),
        "precision": precision,
        "dimensions": {key: int(value) for key, value in dims.items()},
        "p_depends_on_theta": bool(qp.p_depends_on_theta),
        "osqp_parameters": parameters,
        "theta_layout": qp.theta_layout.describe(),
        "solver_settings": solver_settings(settings),
        "config_hash": config_hash,
        "qp_fingerprint": qp_fingerprint(qp),
        "symbol_prefix": prefix,
        "c_api": {"header": f"{prefix}solver.h", "solve": f"{prefix}solve",
                  "library": f"{prefix}solver", "test_program": f"{prefix}test"},
        "python_module": module,
        "versions": {"casadi": ca.__version__, "osqp": osqp_version,
                     "templates": templates_hash},
    }


def dumps(manifest: dict) -> str:
    return json.dumps(manifest, indent=2, sort_keys=True) + "\n"


def write_manifest(folder: Path, manifest: dict) -> None:
    """Write ``manifest.json`` atomically (a reader sees the old file or the new one)."""
    path = Path(folder) / MANIFEST
    text = dumps(manifest)
    if path.is_file() and path.read_text(errors="replace") == text:
        return
    partial = path.with_name(f".{MANIFEST}.partial")
    partial.write_text(text)
    os.replace(partial, path)


def read_manifest(folder: Path) -> dict | None:
    """The folder's manifest, None when it has none; ManifestMismatchError when unreadable."""
    path = Path(folder) / MANIFEST
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        reason = str(exc)
    else:
        if isinstance(data, dict) and isinstance(data.get("problem"), str) \
                and isinstance(data.get("horizon"), int):
            return data
        reason = f"a JSON {type(data).__name__} without problem and horizon, not a manifest"
    named = re.fullmatch(r"(\w+)_N(\d+)", Path(folder).name)
    command = (generate_command(folder, {"problem": named[1], "horizon": int(named[2])}, True)
               if named else f"`dmpc-codegen generate --force ... --out {Path(folder).parent}`")
    raise ManifestMismatchError(f"{path}: unreadable manifest ({reason}); regenerate the "
                                f"folder with {command}") from None


def differences(found: dict, wanted: dict, keys=_MATCH_KEYS) -> list[str]:
    """Human-readable list of the keys on which two manifests disagree."""
    problems = []
    for key in keys:
        if key == "templates":
            have = found.get("versions", {}).get("templates")
            want = wanted.get("versions", {}).get("templates")
        else:
            have, want = found.get(key), wanted.get(key)
        if have == want:
            continue
        if key == "templates":
            problems.append("it was generated from other dmpc-codegen templates (another "
                            "version of this package)")
        elif key == "qp_fingerprint":
            problems.append("the QP differs (qp_fingerprint "
                            f"{str(have)[:12]} != {str(want)[:12]}: the config changed since generation)")
        elif key == "solver_settings" and isinstance(have, dict) and isinstance(want, dict):
            keys_ = sorted(set(have) | set(want))
            diff = [f"{k}={have.get(k)!r} (wanted {want.get(k)!r})" for k in keys_
                    if have.get(k) != want.get(k)]
            problems.append("solver settings differ: " + ", ".join(diff))
        else:
            problems.append(f"{key} is {have!r}, wanted {want!r}")
    return problems


def is_current(found: dict | None, wanted: dict, ignore: tuple[str, ...] = ()) -> bool:
    """True when a folder's manifest equals what generating now would write (but ``ignore``)."""
    if found is None:
        return False
    return dumps({k: v for k, v in found.items() if k not in ignore}) == \
        dumps({k: v for k, v in wanted.items() if k not in ignore})


def generate_command(folder: Path, wanted: dict, force: bool = False) -> str:
    """The command line that (re)generates the requested solver into ``folder``'s parent."""
    inner = str(wanted["problem"]).startswith("inner_")
    return (f"`dmpc-codegen generate{' --force' if force else ''} --config <the run's config> "
            f"--problem {wanted['problem']} "
            f"--{'inner-horizon' if inner else 'horizon'} {wanted['horizon']} "
            f"--out {Path(folder).parent}`")


def check_loadable(folder: Path, found: dict | None, wanted: dict) -> None:
    """Raise ManifestMismatchError unless ``found`` describes the requested solver."""
    if found is None:
        raise ManifestMismatchError(
            f"{folder}: no {MANIFEST} (not generated, or its build failed); run "
            + generate_command(folder, wanted))
    problems = differences(found, wanted)
    if problems:
        raise ManifestMismatchError(
            f"{Path(folder) / MANIFEST} does not match the requested solver: "
            + "; ".join(problems) + ". Regenerate with " + generate_command(folder, wanted))
