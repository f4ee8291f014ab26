"""Campaigns with a compared factor (``compare:``): paired runs, resume, report, refusals; and
the polar distribution."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.stats import binomtest

from dmpc_codegen.campaign import runner
from dmpc_codegen.campaign.draws import Tasks, config_for, make_draws, make_tasks
from dmpc_codegen.campaign.record import FIXED_KEYS, DamagedRecord, RecordLayout, RunRecord
from dmpc_codegen.campaign.replay import replay
from dmpc_codegen.campaign.report import write_report
from dmpc_codegen.campaign.spec import parse_spec
from dmpc_codegen.campaign.store import RESULTS, compact, read_runs, record_path, write_record
from dmpc_codegen.campaign.worker import run_one

from .helpers.campaign import (TINY_BASE, campaign_run, landing_columns, one_line_error,
                               write_spec)

KEY = "estimation.disturbance"
COMPARE = '\ncompare:\n  estimation.disturbance: ["off", "on"]\n'
VARY = """
  initial.usv.position: {uniform: [[-3.0, -3.0], [3.0, 3.0]]}
  comms.delay_steps: {choice: [0, 1]}"""


def compare_spec(tmp_path: Path, runs: int = 2, algorithms=("distributed",),
                 compare: str = COMPARE, vary: str = VARY, base: str = TINY_BASE) -> Path:
    spec = write_spec(tmp_path, runs=runs, algorithms=algorithms, vary=vary, base=base)
    spec.write_text(spec.read_text() + compare)
    return spec


def changed_keys(a: dict, b: dict, prefix: str = "") -> list[str]:
    keys = []
    for key in sorted(set(a) | set(b)):
        if isinstance(a.get(key), dict) and isinstance(b.get(key), dict):
            keys += changed_keys(a[key], b[key], f"{prefix}{key}.")
        elif a.get(key) != b.get(key):
            keys.append(f"{prefix}{key}")
    return keys


# ── pairing ───────────────────────────────────────────────────────────────────────────────

def test_each_compared_value_flies_the_same_draw_and_seed_and_changes_only_its_key(tmp_path):
    spec_path = compare_spec(tmp_path, runs=3, algorithms=("distributed", "cascade"))
    campaign = runner.prepare(spec_path, tmp_path / "out")
    tasks = list(campaign.tasks)
    assert [t.run_id for t in tasks[:4]] == ["distributed-off-000000", "distributed-on-000000",
                                             "cascade-off-000000", "cascade-on-000000"]
    assert len(tasks) == 3 * 2 * 2 and len({t.run_id for t in tasks}) == 12
    for off, on in zip(tasks[::2], tasks[1::2]):
        assert off.draw == on.draw and off.algorithm == on.algorithm  # values, run seed
        assert (off.compared, on.compared) == ({KEY: "off"}, {KEY: "on"})
        a, b = config_for(campaign.base, off), config_for(campaign.base, on)
        assert changed_keys(a.to_dict(), b.to_dict()) == [KEY]
        assert a.seed == b.seed == off.draw.seed and a.world.seed == b.world.seed
        assert Tasks(campaign.spec).find(on.run_id) == on
    campaign.close()
    # The "off" runs are the campaign without the compared key: the same landings.
    (tmp_path / "plain").mkdir()
    plain = runner.prepare(write_spec(tmp_path / "plain", runs=3, vary=VARY, base=TINY_BASE,
                                      algorithms=("distributed", "cascade")), tmp_path / "p")
    for task, twin in zip(plain.tasks, tasks[::2]):
        assert task.draw == twin.draw and config_for(plain.base, task) == config_for(
            campaign.base, twin)
    plain.close()


def test_compared_runs_are_recorded_with_their_value_and_differ_only_by_it(tmp_path):
    campaign = runner.prepare(compare_spec(tmp_path, runs=1), tmp_path / "out")
    off, on = (run_one(campaign.base, task) for task in campaign.tasks)
    campaign.close()
    assert (off.compared, on.compared) == ({KEY: "off"}, {KEY: "on"})
    assert off.error is on.error is None
    assert off.seed == on.seed and off.draw == on.draw == 0
    assert off.drawn and all(k.startswith(("initial.", "comms.")) for k in off.drawn)
    assert off.drawn == on.drawn
    assert off.config_hash != on.config_hash


def test_a_run_record_is_one_flat_json_object_and_reads_back_as_written(tmp_path):
    campaign = runner.prepare(compare_spec(tmp_path, runs=1), tmp_path / "out")
    record = run_one(campaign.base, campaign.tasks[1])
    campaign.close()
    write_record(campaign.out_dir, record)
    data = json.loads(record_path(campaign.out_dir, record.run_id).read_text())
    assert (data["run_id"], data[KEY], data["draw"], data["error"]) == (
        "distributed-on-000000", "on", 0, None)
    assert set(data) == set(FIXED_KEYS) | {KEY} | set(record.drawn) | set(record.metrics)
    assert sorted(record.drawn) == ["comms.delay_steps", "initial.usv.position[0]",
                                    "initial.usv.position[1]"]
    assert "steps" in record.metrics and not set(record.metrics) & set(record.drawn)
    read = read_runs(campaign.out_dir, campaign.spec).records[record.run_id]
    assert (read.compared, read.drawn, read.metrics.keys()) == (
        record.compared, record.drawn, record.metrics.keys())
    assert json.dumps(read.to_json(), sort_keys=True) == json.dumps(data, sort_keys=True)


@pytest.mark.parametrize("data", [[1], {"run_id": "distributed-off-000001", "draw": 0,
                                        "error": None},
                                  {"run_id": "distributed-off-000000", "draw": "0",
                                   "error": None},
                                  {"run_id": "distributed-off-000000", "draw": 0}])
def test_json_that_is_not_the_record_of_its_run_is_a_damaged_record(data):
    with pytest.raises(DamagedRecord, match="^not the record of this run$"):
        RunRecord.from_json(data, Path("runs/distributed-off-000000.json"), RecordLayout())


def test_a_record_written_before_lists_were_split_resumes_and_compacts_into_columns(tmp_path):
    spec = write_spec(tmp_path, runs=1, algorithms=("distributed",), base=TINY_BASE)
    campaign = runner.prepare(spec, tmp_path / "out")
    campaign.close()
    old = {"run_id": "distributed-000000", "algorithm": "distributed", "draw": 0, "seed": 7,
           "version": "0.1", "error": None, "config_hash": None, "wall_time_s": 0.5,
           "comms.delay_steps": 1, "landed": True, "safety_violation_steps": 2,
           "disturbance_estimate.uav.final": [0.5, -0.25, 0.0]}
    (campaign.out_dir / "runs").mkdir()
    record_path(campaign.out_dir, old["run_id"]).write_text(json.dumps(old))
    (read,) = read_runs(campaign.out_dir, campaign.spec).records.values()
    assert read.landed and read.unsafe and read.drawn == {"comms.delay_steps": 1}
    assert read.metrics["disturbance_estimate.uav.final"] == [0.5, -0.25, 0.0]
    (row,) = compact(campaign.out_dir, campaign.spec).to_pylist()
    assert [row[f"disturbance_estimate.uav.final[{i}]"] for i in range(3)] == [0.5, -0.25, 0.0]
    assert (row["run_id"], row["landed"], row["comms.delay_steps"]) == (old["run_id"], True, 1)
    result = campaign_run(spec, campaign.out_dir, "--resume")
    assert result.exit_code == 0 and "0 runs finished, 1 already done" in result.output


def test_resume_with_a_compared_factor_flies_each_remaining_run_once_and_replays(tmp_path):
    spec = compare_spec(tmp_path, runs=2)
    out = tmp_path / "out"
    assert campaign_run(spec, out, "--limit", "3").exit_code == 0
    assert sorted(p.stem for p in (out / "runs").iterdir()) == [
        "distributed-off-000000", "distributed-off-000001", "distributed-on-000000"]
    before = (out / "runs" / "distributed-on-000000.json").read_bytes()
    result = campaign_run(spec, out, "--resume")
    assert result.exit_code == 0 and "1 runs finished, 3 already done" in result.output
    assert (out / "runs" / "distributed-on-000000.json").read_bytes() == before
    table = pq.read_table(out / RESULTS)
    assert table.column_names[8] == KEY  # after the fixed columns, before the drawn ones
    rows = table.to_pylist()
    assert [(r["run_id"], r[KEY], r["draw"]) for r in rows] == [
        ("distributed-off-000000", "off", 0), ("distributed-on-000000", "on", 0),
        ("distributed-off-000001", "off", 1), ("distributed-on-000001", "on", 1)]
    fresh = tmp_path / "fresh"
    assert campaign_run(spec, fresh).exit_code == 0
    assert landing_columns(pq.read_table(fresh / RESULTS)) == landing_columns(table)
    result, _ = replay(runner.open_campaign(out), "distributed-on-000001", plots=False)
    recorded = next(r for r in rows if r["run_id"] == "distributed-on-000001")
    for key in ("landed", "min_safety_margin_m", "steps", "touchdown_distance_m"):
        assert result.summary[key] == recorded[key], key


def test_a_folder_recorded_before_compare_existed_still_resumes(tmp_path):
    spec = write_spec(tmp_path, runs=1, algorithms=("distributed",), base=TINY_BASE)
    runner.prepare(spec, tmp_path / "out").close()
    meta_path = tmp_path / "out" / runner.CAMPAIGN
    meta = json.loads(meta_path.read_text())
    del meta["spec"]["compare"]  # as the campaign code before compare: wrote it
    meta_path.write_text(json.dumps(meta))
    runner.prepare(spec, tmp_path / "out", resume=True).close()


# ── report: McNemar and touchdown quality against the records ──────────────────────────────

def fake_records(campaign, rng) -> list[RunRecord]:
    """Records of every task with chosen outcomes ("on" lands more often, is unsafe less)."""
    records = []
    for task in campaign.tasks:
        on = task.compared[KEY] == "on"
        touched = rng.random() < 0.85
        speed = float(rng.uniform(0.0, 0.4 if on else 0.9)) if touched else None
        records.append(RunRecord(
            task.run_id, task.algorithm, task.draw.index, task.draw.seed, "test", "x", None,
            0.1, {KEY: task.compared[KEY]}, metrics={
            "landed": bool(touched and rng.random() < (0.95 if on else 0.6)),
            "safety_violation_steps": int(rng.random() < (0.05 if on else 0.3)) * 3,
            "min_safety_margin_m": float(rng.uniform(-0.5, 2.0)),
            "touchdown_relative_speed_mps": speed,
            "touchdown_distance_m": float(rng.uniform(0, 1)) if touched else None,
            "touchdown_pad_tilt_deg": float(rng.uniform(0, 12)) if touched else None,
            "touchdown_vertical_speed_mps": speed}))
    return records


def test_report_mcnemar_and_touchdown_tiers_match_the_records(tmp_path):
    spec = compare_spec(tmp_path, runs=40, algorithms=("distributed", "cascade"))
    campaign = runner.prepare(spec, tmp_path / "out")
    records = fake_records(campaign, np.random.default_rng(5))
    for record in records:
        write_record(campaign.out_dir, record)
    records = [record.to_json() for record in records]  # as the table's rows
    campaign.close()
    report = write_report(runner.open_campaign(tmp_path / "out")).read_text()
    assert f"## Compared on the same draws: `{KEY}`" in report
    for algorithm in ("distributed", "cascade"):
        mine = {v: {r["draw"]: r for r in records if r["algorithm"] == algorithm
                    and r[KEY] == v} for v in ("off", "on")}
        for name, label, flag in (("landed", "landed", lambda r: r["landed"]),
                                  ("unsafe", "any safety violation",
                                   lambda r: r["safety_violation_steps"] > 0)):
            b = sum(flag(mine["off"][d]) and not flag(mine["on"][d]) for d in range(40))
            c = sum(flag(mine["on"][d]) and not flag(mine["off"][d]) for d in range(40))
            both = sum(flag(mine["on"][d]) and flag(mine["off"][d]) for d in range(40))
            p = binomtest(min(b, c), b + c, 0.5).pvalue
            assert b + c > 0
            assert (f"| {label} | {algorithm}/off | {algorithm}/on | {b} | {c} | {both} | "
                    f"{p:.3g} |") in report, (name, algorithm)
        for value, runs in mine.items():
            speeds = np.array([r["touchdown_relative_speed_mps"] for r in runs.values()
                               if r["touchdown_relative_speed_mps"] is not None])
            tiers = [int((speeds <= 0.3).sum()), int(((speeds > 0.3) & (speeds <= 0.5)).sum()),
                     int((speeds > 0.5).sum()), 40 - speeds.size]
            tilt = np.percentile([r["touchdown_pad_tilt_deg"] for r in runs.values()
                                  if r["touchdown_pad_tilt_deg"] is not None], 95)
            line = next(x for x in _section(report, algorithm) if x.startswith(f"| {value} |"))
            cells = [c.strip() for c in line.strip("|").split("|")]
            assert [int(c) for c in cells[-4:]] == tiers and sum(tiers) == 40
            assert cells[6] == f"{tilt:.2f}"
            assert cells[5] == " / ".join(f"{np.percentile(speeds, q):.3f}" for q in (50, 95))
    # Between algorithms, the pairs are within one compared value, never across.
    assert "| landed | distributed/off | cascade/off |" in report
    assert "| landed | distributed/off | cascade/on |" not in report


def test_a_factor_of_null_and_a_number_reports_both_arms(tmp_path):
    """[null, 0.25]: the column is JSON text ("0.25"); the numbered arm was dropped."""
    key = "landing.touchdown_closing_mps"
    spec = compare_spec(tmp_path, runs=6, compare=f"\ncompare:\n  {key}: [null, 0.25]\n")
    campaign = runner.prepare(spec, tmp_path / "out")
    for task in campaign.tasks:
        limited = task.compared[key] is not None
        write_record(campaign.out_dir, RunRecord(
            task.run_id, task.algorithm, task.draw.index, task.draw.seed, "test", "x", None,
            0.1, {key: task.compared[key]}, metrics={
                "landed": not limited, "safety_violation_steps": 0,
                "min_safety_margin_m": 1.0, "touchdown_relative_speed_mps": None,
                "touchdown_distance_m": None, "touchdown_pad_tilt_deg": None,
                "touchdown_vertical_speed_mps": None}))
    campaign.close()
    report = write_report(runner.open_campaign(tmp_path / "out")).read_text()
    assert "| landed | distributed/null | distributed/0.25 | 6 | 0 | 0 |" in report


def _section(report: str, algorithm: str) -> list[str]:
    text = report.split(f"### {algorithm}\n", 1)[1]
    return text.split("\n### ", 1)[0].split("\n## ", 1)[0].splitlines()


# ── refusals ──────────────────────────────────────────────────────────────────────────────

@pytest.mark.parametrize("compare,fragment", [
    ("\ncompare:\n  comms.delay_steps: [0, 1]\n",
     "compare: comms.delay_steps is also varied (comms.delay_steps)"),
    ("\ncompare:\n  comms: [{}, {delay_steps: 1}]\n", "compare: comms is also varied"),
    ("\ncompare:\n  algorithm: [distributed, cascade]\n", "compare: algorithm cannot be compared"),
    ("\ncompare:\n  seed: [1, 2]\n", "compare: seed cannot be compared"),
    ('\ncompare:\n  estimation.disturbance: ["off"]\n',
     "compare.estimation.disturbance: needs at least two distinct values"),
    ('\ncompare:\n  estimation.disturbance: ["off", "maybe"]\n',
     "compare.estimation.disturbance: value 'maybe' makes an invalid config on draw 0: "
     "estimation.disturbance: must be one of off, on, got 'maybe'"),
    ("\ncompare:\n  estimation.disturbance: [off, true]\n",
     "value True makes an invalid config on draw 0: estimation.disturbance: must be one of "
     "off, on, got True"),
    ("\ncompare:\n  estimation.nothing: [1, 2]\n",
     "compare.estimation.nothing: value 1 makes an invalid config on draw 0: "
     "estimation.nothing: unknown key"),
    ('\ncompare:\n  estimation.disturbance: ["off", "on"]\n  comms.loss_probability: [0, 1]\n',
     "compare: one key only"),
])
def test_a_bad_compared_factor_is_refused_with_one_line_naming_it(tmp_path, compare, fragment):
    spec = compare_spec(tmp_path, compare=compare)
    line = one_line_error(campaign_run(spec, tmp_path / "out"))
    assert fragment in line, line
    assert not (tmp_path / "out").exists()


# ── polar draws and nested keys ───────────────────────────────────────────────────────────

def test_polar_draws_speed_and_direction_uniformly_and_records_both():
    spec = parse_spec({"base": "x", "algorithms": ["distributed"], "runs": 400, "seed": 1,
                       "vary": {"w": {"polar": {"speed": [2.0, 12.0],
                                                "direction_deg": [0.0, 360.0]}}}})
    draws = make_draws(spec)
    speed = np.array([d.derived["w.speed"] for d in draws])
    direction = np.array([d.derived["w.direction_deg"] for d in draws])
    vectors = np.array([d.values["w"] for d in draws])
    assert speed.min() >= 2.0 and speed.max() <= 12.0 and np.ptp(speed) > 9.0
    assert direction.min() >= 0.0 and direction.max() < 360.0
    assert np.allclose(np.hypot(vectors[:, 0], vectors[:, 1]), speed)
    assert np.allclose(np.degrees(np.arctan2(vectors[:, 1], vectors[:, 0])) % 360, direction)
    quadrants = np.histogram(direction, bins=[0, 90, 180, 270, 360])[0]
    assert quadrants.min() > 70  # every direction, not the diagonals of a per-axis uniform
    assert make_draws(spec) == draws


@pytest.mark.parametrize("bad", [{"speed": [-1.0, 2.0]}, {"speed": [3.0, 2.0]},
                                 {"speed": [0.0, 2.0], "direction_deg": [90.0, 0.0]},
                                 {"speed": [0.0, math.inf]}])
def test_a_bad_polar_is_refused_naming_the_key(bad):
    with pytest.raises(Exception, match=r"vary\.w\.polar: need finite 0 <= speed low"):
        parse_spec({"base": "x", "algorithms": ["distributed"], "runs": 1,
                    "vary": {"w": {"polar": bad}}})


@pytest.mark.parametrize("inner_first", [True, False])
def test_a_key_inside_a_varied_section_is_set_after_it_and_leaves_the_spec_alone(inner_first):
    inner = {"world.sea.current_mps": {"polar": {"speed": [0.5, 1.0]}}}
    outer = {"world.sea": {"grid": [{"significant_wave_height_m": 0.3, "peak_period_s": 2.3}]}}
    vary = {**inner, **outer} if inner_first else {**outer, **inner}
    spec = parse_spec({"base": "x", "algorithms": ["distributed"], "runs": 3, "vary": vary})
    base = runner.load_config(Path(__file__).resolve().parents[1] / "configs" / "paper.yaml")
    for task in make_tasks(spec, make_draws(spec)):
        sea = config_for(base, task).world.sea
        assert sea.significant_wave_height_m == 0.3
        assert np.allclose(sea.current_mps, task.draw.values["world.sea.current_mps"])
    assert spec.vary["world.sea"].grid == [{"significant_wave_height_m": 0.3,
                                            "peak_period_s": 2.3}]
