"""Stage 7b: cross builds of a solver folder for the drone computer (ARM Linux).

``generate --target aarch64-linux-gnu`` (or ``arm-linux-gnueabihf``) builds, besides the host
build, the folder's static library and C test program with the Debian cross compiler
``<triplet>-gcc`` into ``<folder>/build-<triplet>/``, using a CMake toolchain file written
there.  The Python extension is not cross-built (it would need the target's Python headers).
The C test program runs here under ``qemu-<arch> -L /usr/<triplet>`` (user-mode emulation),
which checks the build's solution, not its speed.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from ..errors import CodegenError
from .folder import BUILD_DIR
from .wrapper import render


@dataclass(frozen=True)
class Target:
    triplet: str     # GNU triplet, also the prefix of the cross compiler and the sysroot name
    processor: str   # CMAKE_SYSTEM_PROCESSOR
    qemu: str        # qemu-user binary that runs its programs
    debian_package: str


TARGETS = {t.triplet: t for t in (
    Target("aarch64-linux-gnu", "aarch64", "qemu-aarch64", "gcc-aarch64-linux-gnu"),
    Target("arm-linux-gnueabihf", "arm", "qemu-arm", "gcc-arm-linux-gnueabihf"),
)}
INSTALL_HINT = "scripts/install_cross_toolchain.sh"


def target(triplet: str) -> Target:
    if triplet not in TARGETS:
        raise CodegenError(f"--target: unknown target {triplet!r}; choose from "
                           f"{', '.join(TARGETS)}")
    return TARGETS[triplet]


def build_dir(folder: Path, triplet: str) -> Path:
    return Path(folder) / f"{BUILD_DIR}-{triplet}"


def sysroot(triplet: str) -> Path:
    return Path("/usr") / triplet


def cross_compiler(triplet: str) -> str:
    compiler = shutil.which(f"{triplet}-gcc")
    if compiler is None:
        raise CodegenError(f"--target {triplet}: {triplet}-gcc not found on PATH; install the "
                           f"Debian package {target(triplet).debian_package} (see "
                           f"{INSTALL_HINT})")
    return compiler


def emulator(triplet: str) -> str | None:
    """The qemu-user binary for ``triplet``, or None when qemu-user is not installed."""
    return shutil.which(target(triplet).qemu)


def write_toolchain(directory: Path, triplet: str) -> Path:
    """``<directory>/toolchain-<triplet>.cmake`` for ``triplet``'s cross compiler."""
    spec = target(triplet)
    path = Path(directory) / f"toolchain-{triplet}.cmake"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render("toolchain.cmake.j2", triplet=triplet, processor=spec.processor,
                           compiler=cross_compiler(triplet), sysroot=sysroot(triplet),
                           emulator=emulator(triplet)))
    return path


def emulated_command(triplet: str, program: Path) -> list[str]:
    """The command that runs a cross-built program here: ``qemu-<arch> -L /usr/<triplet>``."""
    qemu = emulator(triplet)
    if qemu is None:
        raise CodegenError(f"{program}: cannot run a {triplet} program here: {target(triplet).qemu}"
                           f" not found; install the Debian package qemu-user (see {INSTALL_HINT})")
    return [qemu, "-L", str(sysroot(triplet)), str(program)]
