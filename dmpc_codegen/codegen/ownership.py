"""Which output folders ``generate`` may write into, and one ``generate`` per folder at a time.

``generate`` writes ``CMakeLists.txt``, ``multi_solver_test.c``, ``build/`` and
``<problem>_N<N>/`` into its output folder and replaces what is there.  It therefore writes
only into a folder it owns: one holding the marker file :data:`MARKER` (written when the
folder is new or empty; the repository's ``generated/`` ships with it).  A concurrent second
``generate`` into the same folder is refused: the first holds an exclusive ``flock`` on the
marker for as long as it runs.  A failed run removes the folders it created when they hold
nothing but the marker.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path
from collections.abc import Iterator

from ..errors import OutputFolderError

MARKER = ".dmpc-codegen-output"
MARKER_TEXT = ("This folder is written by `dmpc-codegen generate` (its output folder): it may\n"
               "replace CMakeLists.txt, multi_solver_test.c, build/ and <problem>_N<N>/ here.\n")


def claim_output_dir(out_dir: Path) -> list[Path]:
    """Make ``out_dir`` an owned output folder; return the directories created for it.

    Raises OutputFolderError for an existing, non-empty folder without the marker.
    """
    out_dir = Path(out_dir)
    created = [p for p in (out_dir, *out_dir.parents) if not p.exists()]
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputFolderError(f"--out {out_dir}: exists and is not a folder")
    marker = out_dir / MARKER
    if marker.is_file():
        return []
    if out_dir.is_dir() and any(out_dir.iterdir()):
        raise OutputFolderError(
            f"--out {out_dir}: not a folder made by dmpc-codegen generate (it is not empty and "
            f"has no {MARKER} marker); generate would overwrite its CMakeLists.txt, "
            "multi_solver_test.c, build/ and <problem>_N<N>/. Choose a new or empty folder, or, "
            f"if an earlier dmpc-codegen made it, mark it with `touch {marker}`")
    out_dir.mkdir(parents=True, exist_ok=True)
    marker.write_text(MARKER_TEXT)
    return sorted(created, key=lambda p: len(p.parts), reverse=True)


@contextlib.contextmanager
def owned_output_dir(out_dir: Path) -> Iterator[Path]:
    """Claim and lock ``out_dir`` for the duration of the block (see the module docstring)."""
    out_dir = Path(out_dir)
    marked = (out_dir / MARKER).is_file()
    created = claim_output_dir(out_dir)
    try:
        handle = open(out_dir / MARKER, "rb")  # noqa: SIM115 (held open for the lock)
    except OSError:
        _remove_unused(out_dir, created, not marked)
        raise
    try:
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise OutputFolderError(
                f"--out {out_dir}: another `dmpc-codegen generate` is writing into this folder "
                f"(it holds the lock on {MARKER}); wait for it to finish") from None
        try:
            yield out_dir
        except BaseException:
            _remove_unused(out_dir, created, not marked)
            raise
    finally:
        handle.close()


def _remove_unused(out_dir: Path, created: list[Path], marked_now: bool) -> None:
    """After a failed run: unmark ``out_dir`` if this run marked it and nothing else is in it,
    and remove the folders this run created that are empty (deepest first)."""
    with contextlib.suppress(OSError):
        if marked_now and {p.name for p in out_dir.iterdir()} == {MARKER}:
            (out_dir / MARKER).unlink()
    for folder in created:
        with contextlib.suppress(OSError):
            os.rmdir(folder)  # fails, as wanted, when the folder is not empty
