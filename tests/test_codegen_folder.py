"""generate's output folder: ownership, lock, bad requests, manifests.

None of these compiles a solver: each refusal happens before any build starts.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
from click.testing import CliRunner

from dmpc_codegen.cli import main
from dmpc_codegen.codegen.manifest import read_manifest
from dmpc_codegen.codegen.ownership import MARKER, MARKER_TEXT, owned_output_dir
from dmpc_codegen.errors import ManifestMismatchError, OutputFolderError

REPO = Path(__file__).resolve().parents[1]
CONFIG = str(REPO / "configs" / "paper.yaml")


def generate(*args: str):
    return CliRunner().invoke(main, ["generate", "--config", CONFIG, *args])


def test_refuses_a_folder_it_does_not_own(tmp_path):
    user = tmp_path / "project"
    user.mkdir()
    (user / "CMakeLists.txt").write_text("project(mine C)\n")
    (user / "build").mkdir()
    (user / "build" / "keep.txt").write_text("mine")
    result = generate("--problem", "inner_v", "--inner-horizon", "8", "--out", str(user))
    assert result.exit_code == 2, result.output
    assert f"Error: --out {user}: not a folder made by dmpc-codegen generate" in result.output
    assert f"touch {user / MARKER}" in result.output
    assert (user / "CMakeLists.txt").read_text() == "project(mine C)\n"
    assert (user / "build" / "keep.txt").read_text() == "mine"
    assert sorted(p.name for p in user.iterdir()) == ["CMakeLists.txt", "build"]


def test_new_or_empty_folder_is_claimed_with_a_marker(tmp_path):
    for folder in (tmp_path / "new" / "deeper", tmp_path / "empty"):
        if folder.name == "empty":
            folder.mkdir()
        with owned_output_dir(folder):
            assert (folder / MARKER).read_text() == MARKER_TEXT
            assert [p.name for p in folder.iterdir()] == [MARKER]
            (folder / "CMakeLists.txt").write_text("written by generate")
        with owned_output_dir(folder):  # owned now: reused, and what generate wrote stays
            assert (folder / MARKER).read_text() == MARKER_TEXT
            assert (folder / "CMakeLists.txt").read_text() == "written by generate"


def test_default_generated_folder_is_owned_and_committed():
    assert (REPO / "generated" / MARKER).read_text() == MARKER_TEXT
    tracked = subprocess.run(["git", "ls-files", "--error-unmatch", f"generated/{MARKER}"], cwd=REPO,
                             capture_output=True, text=True)
    assert tracked.returncode == 0, tracked.stderr


def test_concurrent_generate_into_one_folder_is_refused(tmp_path):
    out = tmp_path / "out"
    with owned_output_dir(out):  # another generate is writing here
        result = generate("--problem", "inner_v", "--inner-horizon", "8", "--out", str(out))
        assert result.exit_code == 2, result.output
        assert f"Error: --out {out}: another `dmpc-codegen generate` is writing into this " \
               "folder" in result.output
        with pytest.raises(OutputFolderError, match="another"):
            with owned_output_dir(out):
                pass
    assert not list(out.glob("inner_v_N8"))
    with owned_output_dir(out):  # released
        pass


def test_empty_problem_list_is_an_error(tmp_path):
    out = tmp_path / "out"
    for value in (",", " , ,"):
        result = generate("--problem", value, "--out", str(out))
        assert result.exit_code == 2, result.output
        assert "Error: --problem: no problem names in" in result.output
    assert not out.exists()


def test_failed_run_leaves_no_empty_output_folder(tmp_path):
    out = tmp_path / "a" / "b"
    result = generate("--problem", "vertical", "--horizon", "1", "--out", str(out))
    assert result.exit_code == 2 and "horizon: must be an integer of at least 2" in result.output
    assert not (tmp_path / "a").exists()
    out.mkdir(parents=True)  # an existing empty folder stays, unmarked
    result = generate("--problem", "vertical", "--horizon", "1", "--out", str(out))
    assert result.exit_code == 2 and list(out.iterdir()) == []


def test_manifest_holding_a_list_or_truncated_is_a_clear_error(tmp_path):
    folder = tmp_path / "vertical_N100"
    folder.mkdir()
    good = json.dumps({"problem": "vertical", "horizon": 100, "format": 2})
    for text in ("[]", "{}", '{"problem": "vertical", "hor', ""):
        (folder / "manifest.json").write_text(text)
        with pytest.raises(ManifestMismatchError,
                           match=r"manifest.json: unreadable manifest \(.*\); regenerate the "
                                 r"folder with `dmpc-codegen generate --force --config <the "
                                 r"run's config> --problem vertical --horizon 100 --out "):
            read_manifest(folder)
    (folder / "manifest.json").write_text(good)
    assert read_manifest(folder)["horizon"] == 100
