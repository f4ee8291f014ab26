"""MCAP export for Foxglove: read back with the mcap reader and checked against the CSV."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from dmpc_codegen.config import load_config
from dmpc_codegen.deploy.log import plan_record
from dmpc_codegen.deploy.runner import LOG_FORMAT
from dmpc_codegen.errors import DmpcError
from dmpc_codegen.export import channels, layout
from dmpc_codegen.export.mcap_file import RunRecord, export_mcap, load_run
from dmpc_codegen.plans import read_plans
from dmpc_codegen.safety import min_height
from dmpc_codegen.sim.output import read_run, write_run
from dmpc_codegen.sim.simulator import simulate

from .helpers.cli import run_main as cli

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = """\
extends: {root}/configs/scenarios/nominal.yaml
horizon: 20
duration_s: 3.0
comms: {{dropouts: [{{start_s: 0.5, duration_s: 1.5}}]}}
safety: {{stale_guard_s: 0.5}}
"""
STATE_TOPICS = ("/tf", "/landing", "/uav/state", "/usv/state", "/status")
"""Per-row channels: steps + 1 messages (the final row holds the final state)."""
STEP_TOPICS = ("/uav/command", "/usv/command", "/timing", "/plan/uav", "/plan/usv")
"""Per-iteration channels: one message per step."""


def cli_process(*args):
    return subprocess.run([sys.executable, "-m", "dmpc_codegen.cli", *args], capture_output=True,
                          text=True, cwd=ROOT)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("export")
    (tmp / "s.yaml").write_text(SCENARIO.format(root=ROOT))
    result = simulate(load_config(str(tmp / "s.yaml")))
    return write_run(tmp / "run", result.config, result.rows, result.summary, plots=False,
                     plans=result.plans)


@pytest.fixture(scope="module")
def mcap_path(run_dir):
    return export_mcap(load_run(run_dir), run_dir / "recording.mcap")


def read_mcap(path):
    """(summary, [(topic, log time, decoded protobuf)], [(topic, log time, raw bytes)])."""
    factory, decoders = DecoderFactory(), {}
    messages, raw = [], []
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            raw.append((channel.topic, message.log_time, message.data))
            if channel.message_encoding == "protobuf":
                decode = decoders.setdefault(channel.id, factory.decoder_for("protobuf", schema))
                messages.append((channel.topic, message.log_time, decode(message.data)))
    return summary, messages, raw


def by_topic(raw, topic):
    return [(t, data) for name, t, data in raw if name == topic]


def test_channels_and_schemas_are_present(mcap_path):
    summary, _, _ = read_mcap(mcap_path)
    found = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
    assert set(found) == set(channels.topics(plans=True))
    assert found["/tf"].name == "foxglove.FrameTransforms"
    for topic in ("/scene", "/plan/uav", "/plan/usv"):
        assert found[topic].name == "foxglove.SceneUpdate" and found[topic].encoding == "protobuf"
    for topic, (name, mapping) in channels.NUMERIC.items():
        assert found[topic].name == name and found[topic].encoding == "jsonschema"
        assert set(json.loads(found[topic].data)["properties"]) == set(mapping)


def test_per_step_channels_hold_one_message_per_step(run_dir, mcap_path):
    _, rows, run_summary = read_run(run_dir)
    steps = run_summary["steps"]
    assert len(rows) == steps + 1
    counts = {c.topic: n for c, n in (
        (c, read_mcap(mcap_path)[0].statistics.channel_message_counts[c.id])
        for c in read_mcap(mcap_path)[0].channels.values())}
    assert {t: counts[t] for t in STATE_TOPICS} == dict.fromkeys(STATE_TOPICS, steps + 1)
    assert {t: counts[t] for t in STEP_TOPICS} == dict.fromkeys(STEP_TOPICS, steps)
    assert counts["/scene"] == 1


def test_timestamps_are_simulation_time_and_monotonic(run_dir, mcap_path):
    config, rows, _ = read_run(run_dir)
    _, _, raw = read_mcap(mcap_path)
    times = [t for _, t, _ in raw]
    assert times == sorted(times) and times[0] == 0
    ns = [round(k * config.sample_time * 1e9) for k in range(len(rows))]
    for topic in STATE_TOPICS:
        assert [t for t, _ in by_topic(raw, topic)] == ns
    for topic in STEP_TOPICS:
        assert [t for t, _ in by_topic(raw, topic)] == ns[:-1]


def test_numbers_equal_the_csv(run_dir, mcap_path):
    _, rows, _ = read_run(run_dir)
    _, _, raw = read_mcap(mcap_path)
    for topic, (_, mapping) in channels.NUMERIC.items():
        messages = [json.loads(data) for _, data in by_topic(raw, topic)]
        for message, row in zip(messages, rows):
            expected = {f: row[c] for f, c in mapping.items()
                        if c in row and not (isinstance(row[c], float) and math.isnan(row[c]))}
            assert message == expected, topic
    guard = [json.loads(d).get("guard") for _, d in by_topic(raw, "/status")]
    link = [json.loads(d)["link_down"] for _, d in by_topic(raw, "/status")]
    assert 1 in guard and 0 in guard and 1 in link and 0 in link  # the fixture exercises both


def test_transforms_place_the_vehicles_where_the_csv_says(run_dir, mcap_path):
    _, rows, _ = read_run(run_dir)
    _, messages, _ = read_mcap(mcap_path)
    tfs = [m for topic, _, m in messages if topic == "/tf"]
    for tf, row in zip(tfs, rows):
        frames = {t.child_frame_id: t for t in tf.transforms}
        assert {t.parent_frame_id for t in tf.transforms} == {"world", "usv"}
        uav, usv = frames["uav"].translation, frames["usv"].translation
        assert (uav.x, uav.y, uav.z) == (row["uav_x"], row["uav_y"], row["uav_h"])
        assert (usv.x, usv.y, usv.z) == (row["usv_x"], row["usv_y"], 0.0)
        q = frames["usv"].rotation  # the hull points along the boat's velocity
        heading = math.atan2(2 * q.w * q.z, 1 - 2 * q.z ** 2)
        if math.hypot(row["usv_vx"], row["usv_vy"]) > 0.1:
            assert heading == pytest.approx(math.atan2(row["usv_vy"], row["usv_vx"]), abs=1e-9)


def test_plans_are_lines_of_the_recorded_plans(run_dir, mcap_path):
    _, rows, _ = read_run(run_dir)
    plans = read_plans(run_dir)
    _, messages, _ = read_mcap(mcap_path)
    for role in ("uav", "usv"):
        lines = [m for topic, _, m in messages if topic == f"/plan/{role}"]
        for k, update in enumerate(lines):
            (entity,) = update.entities
            points = np.array([[p.x, p.y, p.z] for p in entity.lines[0].points])
            recorded = plans[role].points[k]
            np.testing.assert_array_equal(points[:, :2], recorded[:, :2].astype(float))
            # The UAV's line is 3-D (its vertical plan's heights; calm sea: pad at z = 0);
            # the USV's plan has no heights and lies on the deck.
            heights = recorded[:, 2].astype(float) if role == "uav" else 0.0
            np.testing.assert_array_equal(points[:, 2], heights)


def test_the_simulator_records_each_agents_plan_at_every_step(run_dir):
    config, rows, summary = read_run(run_dir)
    plans = read_plans(run_dir)
    for role in ("uav", "usv"):
        series = plans[role]
        assert series.step == list(range(summary["steps"])) == series.start
        for k, points in enumerate(series.points):
            assert points.shape == (config.horizon + 1, 3)
            # x̄[0] is the state the agent measured at step k, to OSQP's tolerance; the
            # UAV's plan carries the heights of its vertical plan (2), from h[0] = its
            # height now; the USV plans no height.
            own = ("x", "y", "h") if role == "uav" else ("x", "y")
            measured = [rows[k][f"{role}_{c}"] for c in own]
            np.testing.assert_allclose(points[0, :len(own)], measured,
                                       rtol=config.solver.eps_rel, atol=config.solver.eps_abs)
            assert np.isfinite(points[:, 2]).all() if role == "uav" else np.isnan(points[:, 2]).all()
        if role == "uav":  # the plan descends: its heights are predictions, not h[0] repeated
            assert any(p[-1, 2] < p[0, 2] - 0.05 for p in series.points)


def test_danger_region_is_drawn_on_the_safety_boundary(run_dir, mcap_path):
    config, _, _ = read_run(run_dir)
    _, messages, _ = read_mcap(mcap_path)
    (scene,) = [m for topic, _, m in messages if topic == "/scene"]
    entities = {e.id: e for e in scene.entities}
    assert set(entities) == {"uav", "usv", "pad", "danger_region"}
    region = entities["danger_region"]
    assert region.frame_id == "pad"
    points = np.array([[p.x, p.y, p.z] for p in region.triangles[0].points])
    r = np.hypot(points[:, 0], points[:, 1])
    np.testing.assert_allclose(points[:, 2], min_height(r, config.safety), atol=1e-9)
    assert r.min() == pytest.approx(config.safety.d_l) and r.max() > config.safety.d_s
    pad = entities["pad"].cylinders[0]
    assert pad.size.x == pytest.approx(2 * config.safety.d_l)


def test_two_exports_of_one_run_are_byte_identical(run_dir, mcap_path, tmp_path):
    again = tmp_path / "again.mcap"
    result = cli_process("export", "mcap", str(run_dir), "--out", str(again))  # another process
    assert result.returncode == 0, result.stderr
    assert again.read_bytes() == Path(mcap_path).read_bytes()


def test_a_run_without_plans_exports_without_them(run_dir, tmp_path):
    bare = tmp_path / "bare"
    bare.mkdir()
    for name in ("summary.json", "timeseries.csv", "config.yaml"):
        (bare / name).write_bytes((run_dir / name).read_bytes())
    result = cli("export", "mcap", str(bare))
    assert result.returncode == 0 and "no plans recorded" in result.stdout
    summary, _, _ = read_mcap(bare / "recording.mcap")
    assert {c.topic for c in summary.channels.values()} == set(channels.topics(plans=False))


def copy_run(run_dir, dest):
    """The run's files (without its recording) in ``dest``."""
    dest.mkdir()
    for name in ("summary.json", "timeseries.csv", "config.yaml", "plans.npz"):
        (dest / name).write_bytes((run_dir / name).read_bytes())
    return dest


def test_a_damaged_plans_file_is_a_one_line_error_naming_it(run_dir, tmp_path):
    damaged = copy_run(run_dir, tmp_path / "damaged")
    plans = damaged / "plans.npz"
    plans.write_bytes(plans.read_bytes()[:300])  # truncated: the zip's directory is gone
    result = cli("export", "mcap", str(damaged))
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert f"{plans}: not a plans file" in result.stderr
    assert not (damaged / "recording.mcap").exists()


@pytest.mark.parametrize("drop, named", [
    (("uav_step", "uav_start", "uav_offset", "uav_xyz", "usv_step", "usv_start", "usv_offset",
      "usv_xyz"), "none of the arrays uav_step"),
    (("usv_xyz", "usv_offset"), "missing arrays usv_offset, usv_xyz"),
])
def test_a_plans_file_without_the_plan_arrays_is_an_error_naming_them(run_dir, tmp_path, drop, named):
    other = copy_run(run_dir, tmp_path / "other")
    arrays = dict(np.load(run_dir / "plans.npz"))
    np.savez(other / "plans.npz", unrelated=np.zeros(3),
             **{k: v for k, v in arrays.items() if k not in drop})
    result = cli("export", "mcap", str(other))
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
    assert f"{other / 'plans.npz'}: not a plans file: {named}" in result.stderr
    assert "no plans recorded" not in result.stdout


def test_plan_arrays_that_disagree_in_length_are_an_error(run_dir, tmp_path):
    other = copy_run(run_dir, tmp_path / "other")
    arrays = dict(np.load(run_dir / "plans.npz"))
    arrays["uav_offset"] = arrays["uav_offset"][:-2]
    np.savez(other / "plans.npz", **arrays)
    with pytest.raises(DmpcError, match="uav_step, uav_start, uav_offset and uav_xyz disagree"):
        read_plans(other)


def test_out_naming_a_directory_is_refused_naming_the_flag(run_dir, tmp_path):
    result = cli("export", "mcap", str(run_dir), "--out", str(tmp_path))
    assert result.returncode == 2
    assert f"--out: {tmp_path} is a directory" in result.stderr and ".tmp" not in result.stderr
    assert os.listdir(tmp_path) == []
    with pytest.raises(DmpcError, match=f"^{tmp_path}: cannot write the MCAP file") as caught:
        export_mcap(load_run(run_dir), tmp_path)
    assert ".tmp" not in str(caught.value)


def test_run_dir_together_with_merge_is_refused(run_dir, tmp_path):
    paths, _ = agent_logs(run_dir, tmp_path)
    out = tmp_path / "which.mcap"
    result = cli("export", "mcap", str(run_dir), "--merge", str(paths["uav"]), str(paths["usv"]),
                 "--out", str(out))
    assert result.returncode == 2 and "not both" in result.stderr and str(run_dir) in result.stderr
    assert not out.exists()


def test_shipped_layout_is_current_and_its_topics_exist(mcap_path):
    for name in layout.LAYOUTS:
        assert layout.shipped_layout(name).read_text() == layout.layout_text(name), (
            "run python -m dmpc_codegen.export.layout")
    summary, _, _ = read_mcap(mcap_path)
    topics = {c.topic for c in summary.channels.values()}
    shipped = json.loads(layout.shipped_layout("landing").read_text())
    assert layout.referenced_topics(shipped) <= topics
    assert "/landing" in layout.referenced_topics(shipped)


def agent_logs(run_dir, tmp_path):
    """Two agent logs of the run, as `dmpc-codegen agent` writes them, with plan records."""
    config, rows, _ = read_run(run_dir)
    plans = read_plans(run_dir)
    keys = {"uav": ("uav_x", "uav_y", "uav_h", "uav_vx", "uav_vy", "uav_w", "a_x", "a_y",
                    "w_cmd", "roll", "pitch", "uav_ms", "guard"),
            "usv": ("usv_x", "usv_y", "usv_vx", "usv_vy", "usv_a_x", "usv_a_y", "usv_ms")}
    paths = {}
    for role in ("uav", "usv"):
        lines = [{"type": "header", "format": LOG_FORMAT, "role": role, "algorithm": "distributed",
                  "backend": "python", "config": config.to_dict()}]
        for k, row in enumerate(rows):
            step = {"type": "step", "t": row["t"], "step": k}
            step.update({c: row[c] for c in keys[role] if c in row and row[c] == row[c]})
            if k < len(rows) - 1:
                step.update({"latency_ms": 0.5 + 0.01 * k, "plan_age": k % 3, "late_ms": 0.1,
                             "overrun": 0, "rx": 1, "tx": 1})
                lines.append(plan_record(k, plans[role].start[k], plans[role].points[k]))
            lines.append(step)
        lines.append({"type": "footer", "stop_reason": "landed"})
        paths[role] = tmp_path / f"{role}.jsonl"
        paths[role].write_text("\n".join(json.dumps(x) for x in lines) + "\n")
    return paths, len(rows) - 1


def test_deployed_logs_export_latency_plan_age_and_plans(run_dir, tmp_path):
    paths, steps = agent_logs(run_dir, tmp_path)
    out = tmp_path / "deployed.mcap"
    result = cli("export", "mcap", "--merge", str(paths["uav"]), str(paths["usv"]),
                 "--out", str(out))
    assert result.returncode == 0, result.stderr
    summary, _, raw = read_mcap(out)
    topics = {c.topic for c in summary.channels.values()}
    assert topics == set(channels.topics(plans=True, deploy=True))
    latency = [json.loads(d)["latency_ms"] for _, d in by_topic(raw, "/deploy/uav")]
    assert latency == [0.5 + 0.01 * k for k in range(steps)]
    assert len(by_topic(raw, "/plan/usv")) == steps
    shipped = json.loads(layout.shipped_layout("deployed").read_text())
    assert layout.referenced_topics(shipped) <= topics


def test_export_errors_are_one_line(tmp_path):
    result = cli("export", "mcap", str(tmp_path / "missing"))
    assert result.returncode == 2 and "not a run directory" in result.stderr
    assert "Traceback" not in result.stderr
    result = cli("export", "mcap")
    assert result.returncode == 2 and "RUN_DIR" in result.stderr
    (tmp_path / "x.jsonl").write_text("")
    result = cli("export", "mcap", "--merge", str(tmp_path / "x.jsonl"), str(tmp_path / "x.jsonl"))
    assert result.returncode == 2 and "not an agent log" in result.stderr
    assert os.listdir(tmp_path) == ["x.jsonl"]


def test_deck_motion_moves_and_tilts_the_boat_and_the_pad(run_dir, tmp_path):
    config, rows, summary = read_run(run_dir)
    k = np.arange(len(rows))
    heave, roll, pitch = 0.3 * np.sin(k / 7), 0.1 * np.cos(k / 5), -0.05 * np.sin(k / 3)
    # The world records the altitude as h above the pad plus the pad's height (uav_z).
    moving = [{**r, "deck_heave": h, "deck_roll": a, "deck_pitch": b, "pad_z": h + 0.01,
               "uav_z": r["uav_h"] + h + 0.01} for r, h, a, b in zip(rows, heave, roll, pitch)]
    path = export_mcap(RunRecord(config, moving, dict(summary)), tmp_path / "deck.mcap")
    _, messages, _ = read_mcap(path)
    tfs = [m for topic, _, m in messages if topic == "/tf"]
    for tf, row in zip(tfs, moving):
        frames = {t.child_frame_id: t for t in tf.transforms}
        assert frames["usv"].translation.z == row["deck_heave"]
        assert frames["uav"].translation.z == pytest.approx(row["uav_h"] + row["pad_z"], abs=1e-12)
        q = frames["usv"].rotation
        # Roll and pitch of the boat frame, back from the quaternion (yaw = heading).
        w, x, y, z = q.w, q.x, q.y, q.z
        assert math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)) == pytest.approx(
            row["deck_roll"], abs=1e-9)
        assert math.asin(2 * (w * y - z * x)) == pytest.approx(row["deck_pitch"], abs=1e-9)


def test_3d_view_draws_both_trajectories(run_dir):
    import matplotlib.pyplot as plt

    from dmpc_codegen.sim.plots import VIEW_3D, plot_view_3d, view_3d

    config, rows, _ = read_run(run_dir)
    fig = plt.figure()
    ax = fig.add_subplot(projection="3d")
    view_3d(ax, config, rows)
    uav, usv = (np.array(line.get_data_3d()).T for line in ax.lines[:2])
    np.testing.assert_array_equal(uav, [[r["uav_x"], r["uav_y"], r["uav_h"]] for r in rows])
    np.testing.assert_array_equal(usv, [[r["usv_x"], r["usv_y"], 0.0] for r in rows])
    plt.close(fig)
    summary = {"algorithm": "distributed", "horizon": 20, "landed": True}
    assert plot_view_3d(run_dir, config, rows, summary).name == VIEW_3D
    assert (run_dir / VIEW_3D).read_bytes()[:4] == b"\x89PNG"


def test_deployment_plot_shows_latency_and_plan_age(run_dir, tmp_path):
    import matplotlib.pyplot as plt

    from dmpc_codegen.deploy.log import AgentLog
    from dmpc_codegen.export.plots import DEPLOYMENT, deployment, plot_deployment

    paths, steps = agent_logs(run_dir, tmp_path)
    logs = {role: AgentLog.read(p).rows for role, p in paths.items()}
    fig, (lat, age) = plt.subplots(2, 1)
    deployment(lat, age, logs, 0.05)
    uav_latency, _ = lat.lines
    np.testing.assert_allclose(uav_latency.get_xdata(), np.arange(steps) * 0.05)
    np.testing.assert_array_equal(uav_latency.get_ydata(), [0.5 + 0.01 * k for k in range(steps)])
    np.testing.assert_array_equal(age.lines[0].get_ydata(), [k % 3 for k in range(steps)])
    plt.close(fig)
    assert plot_deployment(tmp_path, logs, 0.05) == tmp_path / DEPLOYMENT


def test_algorithm_1_exchanges_no_plans_and_records_none(tmp_path):
    (tmp_path / "s.yaml").write_text(SCENARIO.format(root=ROOT).replace("3.0", "0.5"))
    result = simulate(load_config(str(tmp_path / "s.yaml")), "centralized")
    assert result.plans is None
    out = write_run(tmp_path / "run", result.config, result.rows, result.summary, plots=False,
                    plans=result.plans)
    assert not (out / "plans.npz").exists() and load_run(out).plans is None


def test_the_disturbance_estimates_get_a_channel_when_estimated(tmp_path):
    config = load_config(ROOT / "configs/scenarios/nominal.yaml").with_overrides({
        "horizon": 20, "duration_s": 3.0, "estimation.disturbance": "on",
        "world.wind.mean_mps": [4.0, 0.0]})
    result = simulate(config, "distributed")
    run = tmp_path / "run"
    write_run(run, result.config, result.rows, result.summary, plots=False)
    out = tmp_path / "run.mcap"
    export_mcap(load_run(run), out)
    summary, _, raw = read_mcap(out)
    assert "/disturbance" in {c.topic for c in summary.channels.values()}
    estimates = [json.loads(data) for topic, _, data in raw if topic == "/disturbance"]
    assert len(estimates) == len(result.rows) - 1
    assert estimates[-1]["uav_x"] == pytest.approx(result.rows[-2]["uav_dist_x"])
    assert set(estimates[-1]) == {"uav_x", "uav_y", "uav_z", "usv_x", "usv_y"}


def test_sim_and_record_never_import_export_even_inside_a_function():
    """export reads sim's runs; an import back (at any depth) would be a package cycle."""
    import ast

    package = Path(__file__).resolve().parents[1] / "dmpc_codegen"
    upward = []
    for path in [*(package / "sim").rglob("*.py"), *(package / "record").rglob("*.py")]:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and "export" in (node.module or "").split("."):
                upward.append(f"{path.relative_to(package)}: {node.module}")
    assert upward == []
