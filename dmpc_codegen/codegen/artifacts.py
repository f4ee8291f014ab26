"""What a build of a solver folder produced, recorded and checked by size and SHA-256.

After a successful build the manifest lists every built file (the Python extension, the
static library, the C test program) as ``{relative path: {"size", "sha256"}}``.  Before the
compiled backend imports the extension, and before ``generate`` skips a folder as up to date,
the files are checked against that record: a truncated extension (an interrupted copy, a full
disk) would otherwise crash the importing process with SIGBUS, and another solver's extension
in its place would fail with an ImportError traceback.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from ..errors import ArtifactError
from .folder import BUILD_DIR

_CHUNK = 1 << 20


def file_record(path: Path) -> dict:
    """``{"size": bytes, "sha256": hex}`` of one file."""
    digest = hashlib.sha256()
    size = 0
    with open(path, "rb") as handle:
        while chunk := handle.read(_CHUNK):
            digest.update(chunk)
            size += len(chunk)
    return {"size": size, "sha256": digest.hexdigest()}


def host_artifacts(folder: Path, manifest: dict, extension: Path) -> list[Path]:
    """The files a host build of ``folder`` makes: extension, static library, C test program."""
    build = Path(folder) / BUILD_DIR
    api = manifest["c_api"]
    return [Path(extension), build / f"lib{api['library']}.a", build / api["test_program"]]


def record_artifacts(folder: Path, paths: list[Path]) -> dict[str, dict]:
    """The manifest's ``artifacts`` entry for ``paths`` (relative to ``folder``, sorted)."""
    folder = Path(folder)
    missing = [p for p in paths if not Path(p).is_file()]
    if missing:
        raise ArtifactError(f"{folder}: the build did not produce "
                            + ", ".join(str(Path(p).relative_to(folder)) for p in missing))
    return {Path(p).relative_to(folder).as_posix(): file_record(Path(p))
            for p in sorted(paths, key=str)}


def artifact_problems(folder: Path, recorded: dict | None, only: list[str] | None = None
                      ) -> list[str]:
    """Why the built files of ``folder`` differ from ``recorded`` (empty list: they match).

    ``only``: check just these relative paths (each must be recorded).
    """
    if not isinstance(recorded, dict) or not recorded:
        return ["the manifest records no built files"]
    names = sorted(recorded) if only is None else list(only)
    problems = []
    for name in names:
        want = recorded.get(name)
        path = Path(folder) / name
        if not isinstance(want, dict) or not {"size", "sha256"} <= set(want):
            problems.append(f"{name} is not recorded in the manifest")
        elif not path.is_file():
            problems.append(f"{name} is missing")
        elif path.stat().st_size != want["size"]:
            problems.append(f"{name} has {path.stat().st_size} bytes, the manifest records "
                            f"{want['size']} (truncated or replaced)")
        elif file_record(path)["sha256"] != want["sha256"]:
            problems.append(f"{name} has other contents than the manifest records (SHA-256 "
                            f"{file_record(path)['sha256'][:12]} != {want['sha256'][:12]}: "
                            "overwritten, e.g. by another solver's build)")
    return problems


def check_artifact(folder: Path, manifest: dict, path: Path, repair: str) -> None:
    """Raise ArtifactError unless the built file ``path`` is exactly what ``manifest`` records.

    ``repair``: the command that rebuilds the folder, quoted in the message.
    """
    folder = Path(folder)
    try:
        name = Path(path).relative_to(folder).as_posix()
    except ValueError:
        name = str(path)
    recorded = manifest.get("artifacts")
    problems = artifact_problems(folder, recorded, [name] if isinstance(recorded, dict) else None)
    if problems:
        raise ArtifactError(f"{folder}: damaged build, not loaded: {'; '.join(problems)}. "
                            f"Rebuild it from clean with {repair}")
