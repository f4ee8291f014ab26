"""Stage 7: compile a generated folder with CMake; exit status and compiler errors surface.

Nothing is downloaded: the CMake project needs only a C compiler and the Python headers of
the running interpreter (for the extension module).  Ninja is used when installed.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import subprocess
import sys
import sysconfig
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import CodegenError
from .folder import BUILD_DIR

LOG_NAME = "dmpc_build.log"
_ERROR_LINE = re.compile(r"(\berror\b|undefined reference|no such file|not found|FAILED:)", re.I)


@dataclass(frozen=True)
class BuildResult:
    folder: Path
    build_dir: Path
    seconds: float


class BuildCancel:
    """Stops the builds that share it: running CMake processes (with their compilers) are
    terminated and new ones refused — what Ctrl-C in ``generate`` does to queued builds."""

    def __init__(self) -> None:
        self._cancelled = False
        self._running: set[subprocess.Popen] = set()
        self._lock = threading.Lock()

    def cancel(self) -> None:
        with self._lock:
            self._cancelled = True
            running = list(self._running)
        for proc in running:
            # Each build runs in its own process group: stop cmake, ninja and the compilers.
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGTERM)

    def run(self, command: list[str], env: dict) -> tuple[int, str]:
        with self._lock:
            if self._cancelled:
                raise CodegenError("build cancelled (interrupted)")
            proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    text=True, env=env, start_new_session=True)
            self._running.add(proc)
        try:
            output, _ = proc.communicate()
        except BaseException:
            # Ctrl-C in this thread: the build's own session does not see the terminal's SIGINT.
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGTERM)
            proc.wait()
            raise
        finally:
            with self._lock:
                self._running.discard(proc)
        if self._cancelled:
            raise CodegenError("build cancelled (interrupted)", output=output)
        return proc.returncode, output


def cmake_executable() -> str:
    exe = shutil.which("cmake")
    if exe is None:
        raise CodegenError("cmake: not found on PATH; install CMake (>= 3.18) and a C compiler "
                           "to build generated solvers")
    return exe


def extension_path(folder: Path, module: str) -> Path:
    """Where the CMake build of ``folder`` puts its Python extension module."""
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    build = Path(folder) / BUILD_DIR
    for candidate in (build / f"{module}{suffix}", build / "Release" / f"{module}{suffix}"):
        if candidate.is_file():
            return candidate
    return build / f"{module}{suffix}"


def available_cores() -> int:
    """CPUs this process may run on: its affinity (a container's or taskset's limit, which
    ``os.cpu_count`` does not see), else the machine's count."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # no sched_getaffinity (macOS, Windows)
        return os.cpu_count() or 1


def configured_elsewhere(build_dir: Path) -> bool:
    """Whether ``build_dir`` holds a CMake cache configured for another build folder."""
    try:
        text = (Path(build_dir) / "CMakeCache.txt").read_text(errors="replace")
    except OSError:
        return False
    found = re.search(r"^CMAKE_CACHEFILE_DIR:INTERNAL=(.*)$", text, re.M)
    return found is not None and Path(found.group(1).strip()).resolve() != Path(build_dir).resolve()


def cmake_build(source_dir: Path, build_dir: Path | None = None, *, jobs: int = 1,
                python: bool = True, targets: list[str] | None = None,
                env: dict | None = None, defines: dict | None = None,
                cancel: BuildCancel | None = None) -> BuildResult:
    """Configure (first time) and build ``source_dir`` in ``build_dir``; raise CodegenError.

    ``cancel``: stops this build when cancelled (from another thread).
    """
    cancel = cancel or BuildCancel()
    source_dir = Path(source_dir).resolve()
    build_dir = Path(build_dir).resolve() if build_dir else source_dir / BUILD_DIR
    build_dir.mkdir(parents=True, exist_ok=True)
    cmake = cmake_executable()
    log = build_dir / LOG_NAME
    start = time.perf_counter()
    outputs: list[str] = []
    if configured_elsewhere(build_dir):
        # A folder copied or moved with its build/: CMake would rebuild the sources of the
        # folder it was configured in (measured: a copy's regenerated solver came out with
        # the original's settings, under a manifest naming the new ones). Configure afresh.
        shutil.rmtree(build_dir)
        build_dir.mkdir(parents=True)
    if not (build_dir / "CMakeCache.txt").is_file():
        configure = [cmake, "-S", str(source_dir), "-B", str(build_dir),
                     "-DCMAKE_BUILD_TYPE=Release", f"-DPython_EXECUTABLE={sys.executable}",
                     f"-DDMPC_BUILD_PYTHON={'ON' if python else 'OFF'}",
                     "-DCMAKE_EXPORT_COMPILE_COMMANDS=ON"]
        configure += [f"-D{key}={value}" for key, value in sorted((defines or {}).items())]
        if shutil.which("ninja"):
            configure += ["-G", "Ninja"]
        _run(configure, "configure", source_dir, log, outputs, env, cancel)
    command = [cmake, "--build", str(build_dir), "--parallel", str(max(1, int(jobs)))]
    for target in targets or []:
        command += ["--target", target]
    _run(command, "build", source_dir, log, outputs, env, cancel)
    return BuildResult(source_dir, build_dir, time.perf_counter() - start)


def _run(command: list[str], step: str, source_dir: Path, log: Path, outputs: list[str],
         env: dict | None, cancel: BuildCancel) -> None:
    try:
        returncode, output = cancel.run(command, {**os.environ, **(env or {})})
    except OSError as exc:
        raise CodegenError(f"{source_dir.name}: cannot run {command[0]}: {exc}") from None
    text = f"$ {' '.join(command)}\n{output}"
    outputs.append(text)
    log.write_text("".join(outputs))
    if returncode != 0:
        raise CodegenError(
            f"{source_dir.name}: CMake {step} failed (exit status {returncode}); "
            f"full log: {log}\n{_error_excerpt(output)}", output=output)


def _error_excerpt(output: str, limit: int = 25) -> str:
    lines = [line for line in output.splitlines() if _ERROR_LINE.search(line)]
    if not lines:
        lines = output.splitlines()[-limit:]
    return "\n".join(lines[:limit])
