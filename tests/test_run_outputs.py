"""The simulate/plot commands as a careless or hostile user meets them: damaged run
directories, a full disk, stale plots, failed solves, Ctrl-C, and the option names."""

import errno
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

import click
import pytest
from click.testing import CliRunner

from dmpc_codegen.cli import main
from dmpc_codegen.config import load_config
from dmpc_codegen.sim.output import write_run
from dmpc_codegen.sim.simulator import simulate

NOMINAL = os.path.abspath("configs/scenarios/nominal.yaml")
RUN_FILES = {"summary.json", "timeseries.csv", "config.yaml"}


def run_cli(*args):
    result = CliRunner().invoke(main, [str(a) for a in args])
    return result.exit_code, result.output


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    path = tmp_path_factory.mktemp("scenario") / "short.yaml"
    path.write_text(f"extends: {NOMINAL}\nhorizon: 30\n")
    return path


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, short):
    out = tmp_path_factory.mktemp("runs") / "run"
    code, output = run_cli("simulate", short, "--out", out, "--no-plots")
    assert code == 0, output
    return out


def _damaged(tmp_path, run_dir, name, content):
    damaged = tmp_path / "damaged"
    shutil.copytree(run_dir, damaged)
    (damaged / name).write_bytes(content((damaged / name).read_bytes()))
    return damaged


@pytest.mark.parametrize("name, content, message", [
    ("timeseries.csv", lambda b: b[:len(b) // 2].rstrip(b"\n0123456789"), "truncated"),
    ("timeseries.csv", lambda b: b"".join(b.splitlines(True)[:10]), "truncated"),
    ("timeseries.csv", lambda b: b"", "empty"),
    ("timeseries.csv", lambda b: bytes(range(256)) * 4, "not a text file"),
    ("timeseries.csv", lambda b: b.replace(b"0.05,", b"abc,", 1), "not a number"),
    ("timeseries.csv", lambda b: b.split(b"\n", 1)[0] + b"\n", "no rows"),
    ("summary.json", lambda b: b[:40], "not valid JSON"),
    ("summary.json", lambda b: b"[1, 2]", "expected a JSON object"),
    ("summary.json", lambda b: b.replace(b'"landed"', b'"landed_"'), "unknown key 'landed_'"),
    ("config.yaml", lambda b: b"horizon: [1,\n", "not valid YAML"),
    ("config.yaml", lambda b: b"horizon: -3\n", "horizon"),
    ("config.yaml", lambda b: b"\x00\x01\x02", "not a text file"),
])
def test_plot_of_a_damaged_run_directory_is_a_one_line_error(tmp_path, run_dir, name,
                                                                 content, message):
    damaged = _damaged(tmp_path, run_dir, name, content)
    code, output = run_cli("plot", damaged)
    assert code == 2, output
    assert output.startswith("Error: ") and output.count("\n") == 1, output
    assert message in output and name in output


def full_disk(budget_bytes):
    """Path.open for timeseries.csv: the file object raises ENOSPC after ``budget`` bytes."""
    real_open = pathlib.Path.open

    def open_(path, *args, **kwargs):
        f = real_open(path, *args, **kwargs)
        if path.name != "timeseries.csv":
            return f
        budget, write = [budget_bytes], f.write

        def limited(text):
            if len(text) > budget[0]:
                write(text[:budget[0]])
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
            budget[0] -= len(text)
            return write(text)
        f.write = limited
        return f
    return open_


def test_a_full_disk_leaves_the_previous_run_intact(tmp_path, monkeypatch, run_dir, short):
    out = tmp_path / "run"
    shutil.copytree(run_dir, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    config = load_config(str(short)).with_overrides({"duration_s": 2.0})
    result = simulate(config, "distributed")
    monkeypatch.setattr(pathlib.Path, "open", full_disk(5000))
    with pytest.raises(OSError, match="No space left"):
        write_run(out, config, result.rows, result.summary, plots=False)
    monkeypatch.undo()
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no staging left behind


def test_no_plots_removes_the_previous_plots(tmp_path, short):
    out = tmp_path / "run"
    code, output = run_cli("simulate", short, "--algorithm", "centralized", "--out", out)
    assert code == 0 and len(list(out.glob("*.png"))) == 4, output  # 3 + the 3-D view
    code, output = run_cli("simulate", short, "--algorithm", "centralized", "--out", out,
                           "--no-plots")
    assert code == 0, output
    assert not list(out.glob("*.png")) and {p.name for p in out.iterdir()} >= RUN_FILES


def test_a_directory_that_is_not_a_run_is_never_replaced(tmp_path, short):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    code, output = run_cli("simulate", short, "--out", out, "--no-plots")
    assert code == 2 and "not a run directory (holds notes.txt)" in output
    assert (out / "notes.txt").read_text() == "keep me"


def test_a_user_file_in_a_previous_run_directory_is_never_deleted(tmp_path, short):
    """Review finding: a marked run directory holding a user's file was replaced, file and all."""
    out = tmp_path / "run"
    code, output = run_cli("simulate", short, "--out", out, "--no-plots")
    assert code == 0, output
    (out / "mynotes.txt").write_text("keep me")
    code, output = run_cli("simulate", short, "--out", out, "--no-plots")
    assert code == 2 and "not a run directory (holds mynotes.txt)" in output
    assert (out / "mynotes.txt").read_text() == "keep me"


def test_failed_solves_and_fallbacks_show_and_strict_exits_1(tmp_path, short):
    starved = tmp_path / "starved.yaml"
    starved.write_text(f"extends: {short}\nduration_s: 2.0\nsolver: {{max_iter: 5}}\n")
    code, output = run_cli("simulate", starved, "--out", tmp_path / "a", "--no-plots")
    assert code == 0, output
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    failures = summary["qp_failures"]
    assert failures["uav"] > 0
    assert f"qp_failures (uav / usv)        {failures['uav']} / {failures['usv']}" in output
    applied = summary["fallbacks_applied"]["previous_plan"]
    assert applied == failures["uav"] + failures["usv"]
    assert f"fallbacks_applied              {applied} (previous_plan {applied}" in output
    code, output = run_cli("simulate", starved, "--out", tmp_path / "b", "--no-plots", "--strict")
    assert code == 1 and f"strict: did not land; {applied} fallbacks applied" in output
    code, output = run_cli("simulate", short, "--out", tmp_path / "c", "--no-plots", "--strict")
    assert code == 0, output


@pytest.mark.slow
def test_ctrl_c_during_simulate_stops_it_with_exit_130(tmp_path):
    """OSQP catches SIGINT during a solve; the run must stop anyway, and write nothing."""
    long = tmp_path / "long.yaml"
    # Far enough that the landing takes minutes of N = 300 solves, however fast the machine
    # (at 40 m it ended inside the sleep below once the simulation got faster; 400 m took
    # 8 s of run on this machine, too close to the sleep for a fast CI one).
    long.write_text(f"extends: {NOMINAL}\nhorizon: 300\nduration_s: 1200.0\n"
                    "initial: {usv: {position: [4000.0, 0.0]}}\n")
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "dmpc_codegen.cli", "simulate", str(long),
                             "--algorithm", "distributed", "--out", str(out), "--no-plots"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stderr.readline().strip() == "distributed"  # the progress bar: the run began
    time.sleep(2.0)  # well inside the landing's solves (~15 ms each at N = 300)
    assert proc.poll() is None, proc.communicate()
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        stdout, stderr = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        stdout, stderr = proc.communicate()
    assert proc.returncode == 130, (stdout, stderr)
    # Stopped, not run to the end (minutes of N = 300 solves); generous for slow CI.
    assert time.monotonic() - sent < 15.0
    assert "Interrupted." in stderr and "Traceback" not in stderr
    assert not out.exists() and list(tmp_path.iterdir()) == [long]


# Ctrl-C while the command's modules are still being imported (seconds on a loaded machine):
# the child sends itself SIGINT from inside the first NumPy import, so no timing is involved.
INTERRUPT_DURING_IMPORTS = """
import os, signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)  # what a terminal's Ctrl-C meets

class InterruptOnImport:
    def find_spec(self, name, path=None, target=None):
        if name == "numpy":
            sys.meta_path.remove(self)
            os.kill(os.getpid(), signal.SIGINT)
        return None

sys.meta_path.insert(0, InterruptOnImport())
from dmpc_codegen.cli import main
main(sys.argv[1:], prog_name="dmpc-codegen")
"""


def test_ctrl_c_during_start_up_imports_is_interrupted_exit_130(tmp_path):
    """Was: a KeyboardInterrupt traceback through the imports, exit by SIGINT (or a
    "Fatal Python error … finalizing" abort)."""
    out = tmp_path / "run"
    result = subprocess.run([sys.executable, "-c", INTERRUPT_DURING_IMPORTS, "simulate", NOMINAL,
                             "--out", str(out), "--no-plots"], capture_output=True, text=True,
                            timeout=120)
    assert (result.returncode, result.stderr.strip()) == (130, "Interrupted."), result.stderr
    assert result.stdout == "" and not out.exists()


def test_simulate_takes_config_and_solver_dir_options(tmp_path, short):
    code, output = run_cli("simulate", "--config", short, "--solver-dir", tmp_path / "none",
                           "--out", tmp_path / "a", "--no-plots")
    assert code == 0, output
    code, output = run_cli("simulate", short, "--solvers", tmp_path / "none",
                           "--out", tmp_path / "b", "--no-plots")
    assert code == 0, output
    assert (json.loads((tmp_path / "a" / "summary.json").read_text())["landing_time_s"]
            == json.loads((tmp_path / "b" / "summary.json").read_text())["landing_time_s"])
    code, output = run_cli("simulate", short, "--config", NOMINAL)
    assert code == 2 and "give the config once" in output
    code, output = run_cli("simulate")
    assert code == 2 and "--config FILE" in output


@pytest.mark.parametrize("path", [("simulate",), ("plot",), ("bench", "landings")])
def test_every_option_has_help(path):
    command = main
    for name in path:
        command = command.get_command(None, name)
    undocumented = [p.name for p in command.params
                    if isinstance(p, click.Option) and not p.help]
    assert undocumented == []
