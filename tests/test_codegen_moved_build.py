"""A generated folder copied or moved with its build/ is rebuilt from its own sources: CMake's
cache names the folder it was configured in, and building there would compile that one's."""

from __future__ import annotations

import shutil

import pytest

from dmpc_codegen.codegen.build import cmake_build, configured_elsewhere


def _cache(build_dir, configured_in):
    build_dir.mkdir(parents=True, exist_ok=True)
    (build_dir / "CMakeCache.txt").write_text(
        f"# For build in directory: {configured_in}\nCMAKE_CACHEFILE_DIR:INTERNAL={configured_in}\n")


def test_a_cache_configured_for_another_build_folder_is_told_apart(tmp_path):
    here, there = tmp_path / "b" / "build", tmp_path / "a" / "build"
    assert not configured_elsewhere(here)  # no cache yet
    _cache(here, here)
    assert not configured_elsewhere(here)
    _cache(here, there)
    assert configured_elsewhere(here)


@pytest.mark.slow
def test_a_copied_folder_builds_its_own_sources(tmp_path):
    original = tmp_path / "a"
    original.mkdir()
    (original / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.18)\nproject(moved C)\n"
        "add_executable(answer answer.c)\n")
    (original / "answer.c").write_text("int main(void) { return 3; }\n")
    cmake_build(original, python=False)
    copy = tmp_path / "b"
    shutil.copytree(original, copy)
    (copy / "answer.c").write_text("int main(void) { return 4; }\n")
    cmake_build(copy, python=False)
    import subprocess

    assert subprocess.run([str(copy / "build" / "answer")]).returncode == 4
    assert subprocess.run([str(original / "build" / "answer")]).returncode == 3
    assert not configured_elsewhere(copy / "build")
