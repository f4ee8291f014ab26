"""Stage 2: name and lay out a generated solver folder; write it deterministically.

Everything is first written into a staging directory; :func:`sync_tree` then copies into the
target folder only the files whose bytes changed and deletes stale ones (the ``build/``
directory is left alone).  Unchanged files keep their modification time, so regenerating an
unchanged problem is byte-identical and CMake rebuilds nothing.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

BUILD_DIR = "build"
MANIFEST = "manifest.json"


def default_out_dir() -> Path:
    """``generated/`` in the working directory, or ``$DMPC_GENERATED_DIR``."""
    return Path(os.environ.get("DMPC_GENERATED_DIR", "generated"))


def folder_name(problem: str, horizon: int) -> str:
    """``generated/<problem>_N<N>/`` — the folder name of one solver."""
    return f"{problem}_N{int(horizon)}"


def symbol_prefix(problem: str, horizon: int) -> str:
    """C symbol prefix of one solver, e.g. ``vertical_n100_`` (a valid C identifier start)."""
    return f"{problem}_n{int(horizon)}_"


def extension_module_name(prefix: str) -> str:
    return f"{prefix}ext"


def is_build_dir(name: str) -> bool:
    """``build`` (host) or ``build-<triplet>`` (a cross build, see cross.py)."""
    return name == BUILD_DIR or name.startswith(BUILD_DIR + "-")


def clean_builds(folder: Path) -> None:
    """Delete every build folder of a solver folder (host and cross builds)."""
    for path in Path(folder).glob(f"{BUILD_DIR}*"):
        if path.is_dir() and is_build_dir(path.name):
            clean_dir(path)


def sync_tree(staging: Path, target: Path, keep: tuple[str, ...] = (MANIFEST,)) -> list[str]:
    """Make ``target`` hold exactly the files of ``staging`` (plus build folders and ``keep``).

    Returns the sorted relative paths whose content changed (new, modified or removed).
    """
    staging, target = Path(staging), Path(target)
    target.mkdir(parents=True, exist_ok=True)
    wanted = {p.relative_to(staging).as_posix() for p in staging.rglob("*") if p.is_file()}
    changed: list[str] = []
    for rel in sorted(wanted):
        src, dst = staging / rel, target / rel
        data = src.read_bytes()
        if dst.is_file() and dst.read_bytes() == data:
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_bytes(data)
        changed.append(rel)
    for path in sorted(target.rglob("*"), reverse=True):
        rel = path.relative_to(target)
        if rel.parts[0] in keep or is_build_dir(rel.parts[0]):
            continue
        if path.is_file() and rel.as_posix() not in wanted:
            path.unlink()
            changed.append(rel.as_posix())
        elif path.is_dir() and not any(path.iterdir()):
            path.rmdir()
    return sorted(changed)


def source_size(folder: Path) -> tuple[int, int]:
    """(number of files, total bytes) of the generated sources (build folders excluded)."""
    folder = Path(folder)
    files = [p for p in folder.rglob("*")
             if p.is_file() and not is_build_dir(p.relative_to(folder).parts[0])]
    return len(files), sum(p.stat().st_size for p in files)


def write_if_changed(path: Path, text: str) -> bool:
    """Write ``text`` unless the file already holds exactly it (keeps its mtime)."""
    path = Path(path)
    if path.is_file() and path.read_text() == text:
        return False
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return True


def remove_file(path: Path) -> None:
    try:
        os.remove(path)
    except FileNotFoundError:
        pass


def clean_dir(path: Path) -> None:
    shutil.rmtree(path, ignore_errors=True)
