"""Stage 6: the CMake build of one solver folder, and of several folders linked together."""

from __future__ import annotations

from pathlib import Path

from .folder import write_if_changed
from .wrapper import render


def write_solver_cmake(folder: Path, context: dict) -> None:
    """``CMakeLists.txt``: static library, C test program, Python extension (no downloads)."""
    folder = Path(folder)
    sources = sorted(p.relative_to(folder).as_posix() for p in (folder / "src").glob("*.c"))
    (folder / "CMakeLists.txt").write_text(
        render("CMakeLists.txt.j2", osqp_sources=sources, **context))


def write_multi_solver_cmake(out_dir: Path, solvers: list[dict]) -> None:
    """``<out>/CMakeLists.txt`` + ``multi_solver_test.c`` linking every listed solver.

    ``solvers``: dicts with ``folder`` (name inside ``out_dir``) and ``prefix``, sorted.
    """
    out_dir = Path(out_dir)
    entries = [{"folder": s["folder"], "prefix": s["prefix"], "PREFIX": s["prefix"].upper()}
               for s in sorted(solvers, key=lambda s: s["folder"])]
    write_if_changed(out_dir / "CMakeLists.txt", render("top_CMakeLists.txt.j2", solvers=entries))
    write_if_changed(out_dir / "multi_solver_test.c",
                     render("multi_solver_test.c.j2", solvers=entries))
