"""Stage 9: every complete solver of an output folder linked into one C test program.

The program solves each solver's nominal θ; linking them together checks that the per-solver
symbol prefixes keep them apart.  It links the static libraries the per-folder builds made.
"""

from __future__ import annotations

import subprocess
from pathlib import Path
from collections.abc import Callable

from ..errors import CodegenError
from . import build as build_stage
from .cmake import write_multi_solver_cmake
from .folder import BUILD_DIR, clean_dir, folder_name
from .manifest import read_manifest

Report = Callable[[str], None]


def complete_folders(out_dir: Path) -> list[dict]:
    """The solver folders of ``out_dir`` that have a manifest (i.e. built successfully)."""
    solvers = []
    for folder in sorted(Path(out_dir).iterdir()):
        manifest = read_manifest(folder) if folder.is_dir() else None
        if manifest and folder.name == folder_name(manifest["problem"], manifest["horizon"]):
            solvers.append({"folder": folder.name, "prefix": manifest["symbol_prefix"]})
    return solvers


def multi_solver_test(out_dir: Path, *, jobs: int = 1, run: bool = True,
                      report: Report = lambda line: None) -> Path | None:
    """Link every complete solver of ``out_dir`` into one C program (-Wall -Werror) and run it.

    Returns the program's path, or None when ``out_dir`` holds fewer than two solvers.
    """
    out_dir = Path(out_dir)
    solvers = complete_folders(out_dir)
    if len(solvers) < 2:
        return None
    write_multi_solver_cmake(out_dir, solvers)
    build_dir = out_dir / BUILD_DIR
    if (build_dir / "CMakeCache.txt").is_file() and not _same_source(build_dir, out_dir):
        clean_dir(build_dir)
    # Link the libraries the per-folder builds made (compiling them again doubles the time).
    result = build_stage.cmake_build(out_dir, build_dir, jobs=jobs, python=False,
                                     targets=["dmpc_multi_solver_test"],
                                     defines={"DMPC_USE_BUILT_SOLVERS": "ON"})
    program = build_dir / "dmpc_multi_solver_test"
    if not run:
        return program
    proc = subprocess.run([str(program)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True)
    if proc.returncode != 0:
        raise CodegenError(f"{program}: exit status {proc.returncode}; a solver did not solve "
                           f"its nominal theta:\n{proc.stdout}", output=proc.stdout)
    last = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ""
    report(f"multi-solver C test ({len(solvers)} solvers in one binary, built in "
           f"{result.seconds:.1f} s): {last}")
    return program


def _same_source(build_dir: Path, source_dir: Path) -> bool:
    cache = (build_dir / "CMakeCache.txt").read_text(errors="replace")
    for line in cache.splitlines():
        if line.startswith("CMAKE_HOME_DIRECTORY:"):
            return Path(line.split("=", 1)[1]).resolve() == source_dir.resolve()
    return False
