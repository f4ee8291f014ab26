"""Merging two agent logs: damaged logs, logs of different runs, guard steps, NaN heights.

The logs are written from a simulated landing (the UAV's fields in one, the USV's in the
other), so the merge must give back the simulator's own margins.
"""

import json
import math

import pytest
from click.testing import CliRunner

from dmpc_codegen.cli import main
from dmpc_codegen.config import load_config
from dmpc_codegen.deploy.merge import merge_logs
from dmpc_codegen.deploy.runner import LOG_FORMAT
from dmpc_codegen.errors import DmpcError
from dmpc_codegen.sim.simulator import simulate

NOMINAL = "configs/scenarios/nominal.yaml"
UAV_FIELDS = ("uav_x", "uav_y", "uav_h", "uav_vx", "uav_vy", "uav_w", "a_x", "a_y", "w_cmd",
              "roll", "pitch", "uav_ms", "guard")
USV_FIELDS = ("usv_x", "usv_y", "usv_vx", "usv_vy", "usv_a_x", "usv_a_y", "usv_ms")


@pytest.fixture(scope="module")
def landing():
    config = load_config(NOMINAL).with_overrides({"horizon": 30})
    return simulate(config, "distributed")


def _log(role, result, fields, t0=1.0e9, **header):
    head = {"type": "header", "format": LOG_FORMAT, "role": role, "algorithm": result.algorithm,
            "backend": "python", "config": result.config.to_dict(), "t0_unix": t0, **header}
    rows = [{"type": "step", "step": r["step"], "t": r["t"],
             **{k: r[k] for k in fields if k in r}, "tx": 1, "rx": 1} for r in result.rows]
    foot = {"type": "footer", "stop_reason": "landed" if role == "uav" else "uav_landed",
            "agent": {"qp_failures": 0}}
    return [head, *rows, foot]


def write_logs(tmp_path, result, uav_edit=None, usv_edit=None, **usv_header):
    """uav.jsonl and usv.jsonl of ``result``; the edits change the record lists first."""
    logs = {"uav": _log("uav", result, UAV_FIELDS), "usv": _log("usv", result, USV_FIELDS, **usv_header)}
    for role, edit in (("uav", uav_edit), ("usv", usv_edit)):
        if edit:
            edit(logs[role])
        (tmp_path / f"{role}.jsonl").write_text("".join(json.dumps(r) + "\n" for r in logs[role]))
    return tmp_path / "uav.jsonl", tmp_path / "usv.jsonl"


def plot_merge(*args):
    result = CliRunner().invoke(main, ["plot", "--merge", *map(str, args)])
    return result.exit_code, result.output


def test_merged_logs_of_a_simulated_landing_give_its_margins(tmp_path, landing):
    config, rows, summary = merge_logs(*write_logs(tmp_path, landing))
    assert [r["margin"] for r in rows] == pytest.approx([r["margin"] for r in landing.rows])
    assert summary["landed"] and summary["safety_violation_steps"] == 0


def test_merged_summary_counts_the_guard_steps(tmp_path, landing):
    held = range(40, 128)  # 88 steps, as in the report

    def guard(records):
        for r in records:
            if r["type"] == "step" and r["step"] in held:
                r["guard"] = 1
    _, _, summary = merge_logs(*write_logs(tmp_path, landing, uav_edit=guard))
    assert summary["deployment"]["guard_steps"] == 88
    assert summary["guard_steps"] == 88


def test_merge_refuses_logs_of_two_different_runs(tmp_path, landing):
    other = load_config(NOMINAL).with_overrides({"horizon": 40})

    def other_config(records):
        records[0]["config"] = other.to_dict()
    with pytest.raises(DmpcError, match="different runs .config digests differ"):
        merge_logs(*write_logs(tmp_path, landing, usv_edit=other_config))

    def later(records):
        records[0]["t0_unix"] += 60.0
    with pytest.raises(DmpcError, match="different runs .started 60.0 s apart"):
        merge_logs(*write_logs(tmp_path, landing, usv_edit=later))
    uav, usv = write_logs(tmp_path, landing, uav_edit=lambda r: r[0].update(session_id="a1"),
                          session_id="b2")
    with pytest.raises(DmpcError, match="session a1 and b2"):
        merge_logs(uav, usv)


def test_nan_heights_in_a_merged_log_are_violations_not_nan(tmp_path, landing):
    blind = (10, 11, 12)

    def nan_heights(records):
        for r in records:
            if r["type"] == "step" and r["step"] in blind:
                r["uav_h"] = math.nan
    uav, usv = write_logs(tmp_path, landing, uav_edit=nan_heights)
    _, _, summary = merge_logs(uav, usv)
    assert summary["nan_margin_steps"] == 3 and summary["safety_violation_steps"] == 3
    assert math.isfinite(summary["min_safety_margin_m"])
    code, output = plot_merge(uav, usv, "--out", tmp_path / "run")
    assert code == 0, output

    def no_nan(text):
        raise AssertionError(f"summary.json holds {text}")
    written = json.loads((tmp_path / "run" / "summary.json").read_text(), parse_constant=no_nan)
    assert written["safety_violation_steps"] == 3


def _drop_key(key, step=5):
    def edit(records):
        del next(r for r in records if r.get("step") == step)[key]
    return edit


def _set_key(key, value, step=5):
    def edit(records):
        next(r for r in records if r.get("step") == step)[key] = value
    return edit


@pytest.mark.parametrize("damage, message", [
    ("uav_row_without_height", "step 5 has no 'uav_h'"),
    ("usv_row_without_position", "step 5 has no 'usv_x'"),
    ("binary_log", "not a text file"),
    ("garbage_line", ":3: not a JSON line"),
    ("header_config_invalid", "invalid config"),
    ("header_without_role", "header has no 'role'"),
    # Review findings: wrong types gave a TypeError traceback, a huge step hung the merge.
    ("uav_height_as_text", "step 5: 'uav_h' is not a number ('7')"),
    ("uav_height_null", "step 5: 'uav_h' is not a number (None)"),
    ("guard_as_text", "step 5: 'guard' is not a number ('yes')"),
    ("step_far_ahead", "steps must increase and stay within"),
])
def test_plot_merge_of_damaged_logs_is_a_one_line_error(tmp_path, landing, damage, message):
    uav_edit = usv_edit = None
    if damage == "uav_row_without_height":
        uav_edit = _drop_key("uav_h")
    elif damage == "usv_row_without_position":
        usv_edit = _drop_key("usv_x")
    elif damage == "header_config_invalid":
        usv_edit = lambda r: r[0]["config"].update(horizon="long")  # noqa: E731
    elif damage == "header_without_role":
        uav_edit = lambda r: r[0].pop("role")  # noqa: E731
    elif damage == "uav_height_as_text":
        uav_edit = _set_key("uav_h", "7")
    elif damage == "uav_height_null":
        uav_edit = _set_key("uav_h", None)
    elif damage == "guard_as_text":
        uav_edit = _set_key("guard", "yes")
    elif damage == "step_far_ahead":
        uav_edit = _set_key("step", 10**12)
    uav, usv = write_logs(tmp_path, landing, uav_edit, usv_edit)
    if damage == "binary_log":
        usv.write_bytes(bytes(range(256)) * 8)
    elif damage == "garbage_line":
        lines = uav.read_text().splitlines(keepends=True)
        uav.write_text("".join(lines[:2] + ["\x00\x01 not json\n"] + lines[2:]))
    code, output = plot_merge(uav, usv, "--out", tmp_path / "run")
    assert code == 2, output
    assert output.startswith("Error: ") and output.count("\n") == 1, output
    assert message in output
    assert not (tmp_path / "run").exists()


def _realistic_link(records, receiver_misses=()):
    """Step k's message arrives at k + 1; none at step 0, none sent in the final state row;
    the receiver's rows in ``receiver_misses`` got nothing."""
    steps = [r for r in records if r["type"] == "step"]
    for r in steps:
        r["rx"] = int(r["step"] > 0 and r["step"] not in receiver_misses)
    steps[-1]["tx"] = 0


def test_a_late_senders_last_message_is_not_counted_lost(tmp_path, landing):
    """On a loaded machine the USV ran its step L - 1 after the UAV's last tick L: that
    message found the UAV stopped; it is not lost, the receiver had ended."""
    last = landing.rows[-1]["step"]
    _, _, summary = merge_logs(*write_logs(
        tmp_path, landing, uav_edit=lambda r: _realistic_link(r, receiver_misses={last}),
        usv_edit=_realistic_link))
    usv_to_uav = summary["deployment"]["links"]["usv_to_uav"]
    assert usv_to_uav == {"sent": last, "lost": 0, "injected": 0, "delivered": last - 1,
                          "after_receiver_stopped": 1}
    assert summary["messages_lost"] == 0
    # A message missing mid-run is still a loss.
    _, _, summary = merge_logs(*write_logs(
        tmp_path, landing, uav_edit=lambda r: _realistic_link(r, receiver_misses={50, last}),
        usv_edit=_realistic_link))
    assert summary["deployment"]["links"]["usv_to_uav"]["lost"] == 1
    assert summary["messages_lost"] == 1


def test_a_real_vehicles_skipped_usv_ticks_merge_into_the_logged_columns(tmp_path, landing):
    """Logs without the truth (MAVLink vehicles): the ticks the USV loop skipped are propagated
    with its state columns only; pad columns there alone made `plot --merge` draw a deck
    from the other rows' empty cells (KeyError 'uav_z')."""
    skipped = (20, 21, 40)

    def skip(records):
        records[:] = [r for r in records if r.get("step") not in skipped]
    uav, usv = write_logs(tmp_path, landing, usv_edit=skip)
    _, rows, _ = merge_logs(uav, usv)
    assert [r["usv_extrapolated"] for r in rows if r["step"] in skipped] == [1, 1, 1]
    assert not any("pad_z" in r for r in rows)  # no world columns the logs did not have
