"""ARM builds of the generated solvers: cross-compiled with the Debian cross
compilers, run here under qemu-user, and compared with the host build's solution.

Emulated runs check the solution only; their timings say nothing about ARM speed.
The tests skip (with the reason) only when the cross toolchain or qemu-user is absent;
``.ci/run`` installs both (scripts/install_cross_toolchain.sh), so CI runs them.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from dmpc_codegen.codegen import cross, generate_solvers
from dmpc_codegen.codegen.build import BUILD_DIR
from dmpc_codegen.config import load_config
from dmpc_codegen.errors import CodegenError

N = 10
REPO = Path(__file__).resolve().parents[1]
CONFIG = load_config(REPO / "configs" / "paper.yaml")
PROBLEMS = ["vertical", "distributed_uav"]
ELF_MACHINE = {"aarch64-linux-gnu": 183, "arm-linux-gnueabihf": 40}  # EM_AARCH64, EM_ARM
# Float builds agree with the host float build to this, x (1 + max |z|): each stops within the
# solver tolerance (eps 1e-3) of the QP's solution, and with rounding that differs between
# targets (GCC contracts a*b+c into FMA on aarch64, not on x86-64 without -march) single
# precision reaches the stopping test at other iterates (measured: 2.6e-3 on aarch64, N = 10).
# The same bound test_codegen.py's float test uses against the host double build.
FLOAT_TOLERANCE = 1e-2


def missing_tools(triplet: str) -> list[str]:
    tools = [f"{triplet}-gcc", cross.TARGETS[triplet].qemu, "cmake"]
    return [tool for tool in tools if shutil.which(tool) is None]


def require(triplet: str) -> None:
    missing = missing_tools(triplet)
    if missing:
        pytest.skip(f"cross toolchain for {triplet} absent: {', '.join(missing)} not found "
                    f"(install gcc-{triplet} and qemu-user: scripts/install_cross_toolchain.sh)")


def available_targets() -> list[str]:
    return [t for t in cross.TARGETS if not missing_tools(t)]


def build(tmp_path_factory, name: str, problems: list[str], use_float: bool) -> Path:
    targets = available_targets()
    if not targets:
        pytest.skip("no cross toolchain installed (scripts/install_cross_toolchain.sh)")
    out = tmp_path_factory.mktemp(name)
    generate_solvers(CONFIG, [(p, N) for p in problems], out, jobs=2, c_test=False,
                     use_float=use_float, targets=targets)
    return out


@pytest.fixture(scope="module")
def double_build(tmp_path_factory):
    return build(tmp_path_factory, "cross_double", PROBLEMS, use_float=False)


@pytest.fixture(scope="module")
def float_build(tmp_path_factory):
    return build(tmp_path_factory, "cross_float", ["vertical"], use_float=True)


def elf_machine(path: Path) -> int:
    header = path.read_bytes()[:20]
    assert header[:4] == b"\x7fELF", path
    return int.from_bytes(header[18:20], "little")


def solution(command: list[str]) -> tuple[str, np.ndarray]:
    """The C test program's summary line and its printed solution z."""
    run = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    lines = run.stdout.splitlines()
    assert [int(line.split()[1]) for line in lines[1:]] == list(range(len(lines) - 1))
    return lines[0], np.array([float(line.split()[2]) for line in lines[1:]])


def programs(out: Path, name: str, triplet: str) -> tuple[list[str], list[str]]:
    folder = out / f"{name}_N{N}"
    prefix = json.loads((folder / "manifest.json").read_text())["symbol_prefix"]
    arm = folder / f"build-{triplet}" / f"{prefix}test"
    assert elf_machine(arm) == ELF_MACHINE[triplet]
    return [str(folder / BUILD_DIR / f"{prefix}test")], cross.emulated_command(triplet, arm)


@pytest.mark.slow
@pytest.mark.parametrize("triplet", list(cross.TARGETS))
def test_cross_double_build_solves_like_the_host(double_build, triplet):
    require(triplet)
    tol = 10 * max(CONFIG.solver.eps_abs, CONFIG.solver.eps_rel)
    for name in PROBLEMS:
        host_cmd, arm_cmd = programs(double_build, name, triplet)
        (host_line, host_z), (arm_line, arm_z) = solution(host_cmd), solution(arm_cmd)
        assert host_line.split()[:6] == arm_line.split()[:6]  # name, N, flag 0, status 1
        assert np.abs(arm_z - host_z).max() <= tol * (1 + np.abs(host_z).max()), name
        manifest = json.loads((double_build / f"{name}_N{N}" / "manifest.json").read_text())
        recorded = manifest["targets"][triplet]["artifacts"]
        prefix = manifest["symbol_prefix"]
        assert sorted(recorded) == sorted([f"build-{triplet}/lib{prefix}solver.a",
                                           f"build-{triplet}/{prefix}test"])
        assert not list((double_build / f"{name}_N{N}" / f"build-{triplet}").glob("*.so"))
        toolchain = (double_build / f"{name}_N{N}" / f"build-{triplet}" /
                     f"toolchain-{triplet}.cmake").read_text()
        assert f"set(CMAKE_C_COMPILER {shutil.which(f'{triplet}-gcc')})" in toolchain


@pytest.mark.slow
@pytest.mark.parametrize("triplet", list(cross.TARGETS))
def test_cross_float_build_solves_like_the_host(float_build, triplet):
    require(triplet)
    host_cmd, arm_cmd = programs(float_build, "vertical", triplet)
    (host_line, host_z), (arm_line, arm_z) = solution(host_cmd), solution(arm_cmd)
    assert host_line.split()[:6] == arm_line.split()[:6]
    assert np.abs(arm_z - host_z).max() <= FLOAT_TOLERANCE * (1 + np.abs(host_z).max())
    header = (float_build / f"vertical_N{N}" / f"vertical_n{N}_solver.h").read_text()
    assert f"typedef float vertical_n{N}_real;" in header


@pytest.mark.slow
def test_cross_build_is_kept_when_current_and_rebuilt_when_damaged(double_build):
    targets = available_targets()
    lines: list[str] = []
    again = generate_solvers(CONFIG, [("vertical", N)], double_build, c_test=False,
                             targets=targets, report=lines.append)
    assert again[0].skipped and all(s is None for s in again[0].cross_s.values())
    library = double_build / f"vertical_N{N}" / f"build-{targets[0]}" / f"libvertical_n{N}_solver.a"
    intact = library.read_bytes()
    library.write_bytes(intact[:1000])
    lines.clear()
    repaired = generate_solvers(CONFIG, [("vertical", N)], double_build, c_test=False,
                                targets=targets[:1], report=lines.append)
    assert repaired[0].skipped and repaired[0].cross_s[targets[0]] > 0
    assert library.read_bytes() == intact
    assert "cross-compiled" in lines[-1]


def test_missing_cross_compiler_is_a_clear_error(tmp_path, monkeypatch):
    which = shutil.which
    monkeypatch.setattr(cross.shutil, "which",
                        lambda name: None if name.endswith("-gcc") else which(name))
    with pytest.raises(CodegenError, match=r"--target arm-linux-gnueabihf: "
                                           r"arm-linux-gnueabihf-gcc not found on PATH; install "
                                           r"the Debian package gcc-arm-linux-gnueabihf"):
        generate_solvers(CONFIG, [("vertical", N)], tmp_path / "out",
                         targets=["arm-linux-gnueabihf"])
    assert not (tmp_path / "out").exists()


def test_a_repeated_target_is_built_and_reported_once_with_a_note(tmp_path, monkeypatch):
    """The CLI's part only (no toolchain needed): generate_solvers is replaced by a recorder."""
    from click.testing import CliRunner

    import dmpc_codegen.cli.generate as cli_generate
    from dmpc_codegen.cli import main

    calls = []
    monkeypatch.setattr(cli_generate, "generate_solvers",
                        lambda *args, **kwargs: calls.append(kwargs["targets"]) or [])
    result = CliRunner().invoke(main, [
        "generate", "--config", str(REPO / "configs" / "paper.yaml"), "--problem", "vertical",
        "--out", str(tmp_path / "out"), "--target", "aarch64-linux-gnu",
        "--target", "arm-linux-gnueabihf", "--target", "aarch64-linux-gnu"])
    assert result.exit_code == 0, result.output
    assert calls == [("aarch64-linux-gnu", "arm-linux-gnueabihf")]
    assert "generate: --target aarch64-linux-gnu given 2 times; built once" in result.stderr
    assert result.stdout.count("aarch64-linux-gnu: static libraries") == 1
    assert result.stdout.count("arm-linux-gnueabihf: static libraries") == 1
