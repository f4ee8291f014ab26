"""Campaigns: spec validation, paired draws, durable results, resume, executors, report."""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner
from scipy.stats import binomtest

from dmpc_codegen.campaign import runner
from dmpc_codegen.campaign.draws import (Tasks, check_compared, config_for, make_draws,
                                         make_tasks, validate_draws)
from dmpc_codegen.campaign.replay import replay
from dmpc_codegen.campaign.report import factor_bins, listed_levels, write_report
from dmpc_codegen.campaign.spec import SpecError, load_spec, parse_spec
from dmpc_codegen.campaign.stats import mcnemar_exact, wilson
from dmpc_codegen.campaign.solvers import solver_sets
from dmpc_codegen.campaign.store import RESULTS, is_timing
from dmpc_codegen.campaign.worker import run_one
from dmpc_codegen.cli import main
from dmpc_codegen.codegen.manifest import qp_fingerprint
from dmpc_codegen.config import config_hash, load_config
from dmpc_codegen.problems import build_problem

from .helpers.campaign import (SMALL_BASE, TINY_BASE, campaign_run, landing_columns,
                               one_line_error, write_spec)

ROOT = Path(__file__).resolve().parents[1]




# ── statistics against their formulas ─────────────────────────────────────────────────────

@pytest.mark.parametrize("k,n", [(0, 10), (3, 10), (10, 10), (47, 300), (1, 1)])
def test_wilson_interval_matches_scipy(k, n):
    mine = wilson(k, n)
    ref = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert mine.low == pytest.approx(ref.low, abs=1e-9)
    assert mine.high == pytest.approx(ref.high, abs=1e-9)


@pytest.mark.parametrize("n", [1, 7, 19, 300, 1000])
def test_wilson_interval_contains_the_rate_at_the_extremes(n):
    """Found on the 900-run campaign: rounding put high just below p = 1 (a negative bar)."""
    assert wilson(n, n).high == 1.0 and wilson(n, n).low < 1.0
    assert wilson(0, n).low == 0.0 and wilson(0, n).high > 0.0


def test_mcnemar_exact_is_the_binomial_tail_of_the_discordant_pairs():
    a = [True] * 9 + [False] * 2 + [True] * 5 + [False] * 4
    b = [False] * 9 + [True] * 2 + [True] * 5 + [False] * 4
    test = mcnemar_exact(a, b)
    assert (test.only_a, test.only_b, test.both, test.neither) == (9, 2, 5, 4)
    tail = sum(math.comb(11, i) for i in range(0, 3)) / 2 ** 11
    assert test.p_value == pytest.approx(min(1.0, 2 * tail))


# ── spec and draws ────────────────────────────────────────────────────────────────────────

def test_draws_are_paired_reproducible_and_inside_their_distributions():
    spec = parse_spec({"base": "x", "algorithms": ["distributed", "cascade"], "runs": 50,
                       "seed": 3, "vary": {
                           "a": {"uniform": [[-1.0, 0.0], [1.0, 2.0]]},
                           "b": {"normal": {"mean": 0.0, "std": 1.0, "low": -0.5, "high": 2.0}},
                           "c": {"choice": [0, 1, 2]}, "g": {"grid": [10, 20, 30]}}})
    draws = make_draws(spec)
    assert len(draws) == 150 and [d.index for d in draws] == list(range(150))
    assert make_draws(spec) == draws  # same campaign seed, same landings
    a = np.array([d.values["a"] for d in draws])
    assert (a[:, 0] >= -1).all() and (a[:, 0] <= 1).all() and (a[:, 1] >= 0).all()
    b = np.array([d.values["b"] for d in draws])
    assert b.min() >= -0.5 and b.max() <= 2.0
    assert {d.values["c"] for d in draws} == {0, 1, 2}
    assert [sum(d.values["g"] == g for d in draws) for g in (10, 20, 30)] == [50, 50, 50]
    assert len({d.seed for d in draws}) == 150
    tasks = make_tasks(spec, draws)
    assert [t.draw for t in tasks[:2]] == [draws[0], draws[0]]  # both algorithms, one draw


@pytest.mark.parametrize("params,where", [("{mean: .nan, std: 0.1}", "mean"),
                                          ("{mean: 0.1, std: .inf}", "std"),
                                          ("{mean: -.inf, std: 0.1, high: 0.3}", "mean")])
def test_normal_with_a_non_finite_mean_or_std_is_refused_naming_the_key(tmp_path, params,
                                                                       where):
    spec = write_spec(tmp_path, vary=f"\n  comms.loss_probability: {{normal: {params}}}")
    line = one_line_error(campaign_run(spec, tmp_path / "out"))
    assert f"vary.comms.loss_probability.normal.{where}: Input should be a finite number" in line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("key", ["algorithm", "seed"])
def test_varying_a_key_the_campaign_sets_per_run_is_refused_naming_it(tmp_path, key):
    values = "[centralized, cascade]" if key == "algorithm" else "[1, 2]"
    spec = write_spec(tmp_path, vary=f"\n  {key}: {{choice: {values}}}\n"
                                     "  comms.delay_steps: {choice: [0, 1]}")
    line = one_line_error(campaign_run(spec, tmp_path / "out"))
    assert f"vary: {key} cannot be varied" in line and "comms.delay_steps" not in line
    assert not (tmp_path / "out").exists()


def test_spec_numbers_are_read_as_in_configs_yaml_1_2(tmp_path):
    spec = write_spec(tmp_path, vary="\n  comms.loss_probability: {uniform: [1e-3, 2E-2]}")
    parsed, _ = load_spec(spec)
    assert parsed.vary["comms.loss_probability"].uniform == [0.001, 0.02]
    spec.write_text(spec.read_text().replace("runs: 2", "runs: 0x10"))
    with pytest.raises(SpecError, match="runs: Input should be a valid integer"):
        load_spec(spec)  # YAML 1.1 read 0x10 as 16


def test_duplicate_key_in_a_spec_is_refused_naming_its_line(tmp_path):
    spec = write_spec(tmp_path, vary="\n  comms.delay_steps: {choice: [0, 1]}"
                                     "\n  comms.delay_steps: {choice: [2]}")
    line = one_line_error(campaign_run(spec, tmp_path / "out"))
    assert f"{spec}: line 7: duplicate key 'comms.delay_steps' (first at line 6)" in line
    spec.write_text("runs: 1\n" + spec.read_text())
    with pytest.raises(SpecError, match="line 4: duplicate key 'runs' \\(first at line 1\\)"):
        load_spec(spec)


@pytest.mark.parametrize("vary,fragment", [
    ("\n  comms.no_such_key: {uniform: [0.0, 1.0]}", "comms.no_such_key"),
    ("\n  comms.loss_probability: {beta: [1, 2]}", "vary.comms.loss_probability: expected one of"),
    ("\n  comms.loss_probability: {uniform: [0.5, 0.1]}", "vary.comms.loss_probability"),
    ("\n  comms.loss_probability: {uniform: [1.2, 1.5]}", "draw 0 (comms.loss_probability=1."),
    ("\n  comms.dropouts[3].start_s: {uniform: [0.5, 1.5]}", "comms.dropouts[3]"),
])
def test_bad_spec_exits_2_with_one_line(tmp_path, vary, fragment):
    spec = write_spec(tmp_path, vary=vary)
    result = CliRunner().invoke(main, ["campaign", "run", str(spec), "--out",
                                       str(tmp_path / "out"), "--workers", "0"])
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0], result.output
    assert not (tmp_path / "out" / RESULTS).exists()


def test_review_limit_still_validates_every_draw(tmp_path):
    """Review: only the first --limit runs were validated, so a try-out passed a spec whose
    full run is refused. Draws 2 and 3 (the second grid cell) are invalid: the try-out flies
    its two runs at once, then the other draws are checked and the command exits 2."""
    spec = write_spec(tmp_path, base=TINY_BASE,
                      vary="\n  comms.loss_probability: {grid: [0.1, 1.5]}")
    result = campaign_run(spec, tmp_path / "out", "--limit", "2")
    assert result.exit_code == 2, result.output
    last = result.output.strip().splitlines()[-1]
    assert last.startswith("Error: the try-out flew, but the full campaign is refused: draw 2 "
                           "(comms.loss_probability=1.5) for distributed: "
                           "comms.loss_probability: must be in [0, 1], got 1.5"), last
    assert "2 runs finished, 0 already done, 0 raised" in result.output
    assert sorted(p.stem for p in (tmp_path / "out" / "runs").iterdir()) == [
        "cascade-000000", "distributed-000000"]


def test_a_limited_try_out_draws_and_checks_only_its_own_runs_before_flying(tmp_path,
                                                                            monkeypatch):
    """`runs: 1000000` with --limit 1 ran nothing for minutes: every draw was made and
    checked first. Now the try-out's runs are; the others are checked after it (progress)."""
    import dmpc_codegen.campaign.draws as draws
    checked, real = [], draws.config_for
    monkeypatch.setattr(draws, "config_for", lambda base, task: checked.append(task.run_id)
                        or real(base, task))
    spec = write_spec(tmp_path, runs=3000, algorithms=("distributed",), base=TINY_BASE,
                      vary="\n  comms.loss_probability: {uniform: [0.0, 0.3]}")
    shown = []
    campaign = runner.prepare(spec, tmp_path / "out", limit=1,
                              progress=lambda tasks: shown.append(len(tasks)) or tasks)
    assert checked == ["distributed-000000"] and shown == [1] and len(campaign.tasks) == 1
    first = np.random.SeedSequence(7).spawn(1)[0].spawn(2)[1]  # child 0 of any spawn(n)
    assert campaign.tasks[0].draw.seed == int(first.generate_state(1, np.uint64)[0])
    runner.check_rest(campaign, progress=lambda tasks: shown.append(len(tasks)) or tasks)
    assert shown == [1, 2999] and checked == [f"distributed-{i:06d}" for i in range(3000)]
    campaign.close()


def test_lazily_made_tasks_are_the_spawned_draws_in_grid_order():
    spec = parse_spec({"base": "x", "algorithms": ["distributed", "cascade"], "runs": 3,
                       "seed": 11, "vary": {"g": {"grid": [1, 2]}, "h": {"grid": ["a", "b"]},
                                            "u": {"uniform": [0.0, 1.0]}}})
    tasks = Tasks(spec)
    seeds = [int(child.spawn(2)[1].generate_state(1, np.uint64)[0])
             for child in np.random.SeedSequence(11).spawn(12)]  # as the README says
    assert len(tasks) == 24
    for k, task in enumerate(tasks):
        index = k // 2
        assert task.run_id == f"{('distributed', 'cascade')[k % 2]}-{index:06d}"
        assert task.draw.seed == seeds[index]
        cell = list(itertools.product([1, 2], ["a", "b"]))[index // 3]
        assert (task.draw.values["g"], task.draw.values["h"]) == cell
        assert tasks.find(task.run_id) == task
    assert list(tasks[5:9]) == list(tasks)[5:9] and len(tasks[5:][2:3]) == 1
    assert tasks[5:][2:3][0] == tasks[7]
    assert tasks.find("cascade-000012") is None and tasks.find("x-000001") is None


def shipped_spec(name: str):
    spec, base_path = load_spec(ROOT / "configs" / "campaigns" / name)
    return spec, load_config(base_path)


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "configs" / "campaigns").glob("*.yaml")))
def test_shipped_campaign_validates_every_draw(name):
    """Every shipped spec, not a list of them (a new spec is checked without being listed)."""
    spec, base = shipped_spec(name)
    check_compared(base, spec)
    tasks = make_tasks(spec, make_draws(spec))
    validate_draws(base, tasks)
    assert len(tasks) == spec.runs * spec.cells * len(spec.algorithms) * len(spec.compared_values)


def test_sea_states_campaign_flies_the_shipped_sea_state_scenarios_and_sea_state_5():
    spec, base = shipped_spec("sea-states.yaml")
    assert spec.algorithms == ["centralized", "distributed", "cascade"] and spec.runs >= 60
    seas = {}
    for task in make_tasks(spec, make_draws(spec)):
        sea = config_for(base, task).world.sea
        seas[sea.significant_wave_height_m] = sea
    assert sorted(seas) == [0.0, 0.1, 0.3, 0.9, 1.9, 3.25]  # sea states 0–5
    for state, height in ((2, 0.3), (3, 0.9), (4, 1.9)):
        shipped = load_config(ROOT / "configs" / "scenarios" / f"sea_state_{state}.yaml")
        assert seas[height] == shipped.world.sea, state
    assert seas[3.25].peak_period_s == pytest.approx(4.3 * math.sqrt(3.25), abs=0.05)
    assert load_spec(ROOT / "configs" / "campaigns" / "sea-states.yaml")[0].compare == {
        "landing.deck": ["fixed", "predicted"]}


def test_wind_campaign_draws_every_direction_turbulence_current_and_sea_state_0_to_3():
    spec, base = shipped_spec("wind.yaml")
    sea_states, _ = shipped_spec("sea-states.yaml")
    assert spec.compare == {"estimation.disturbance": ["off", "on"]}
    assert spec.algorithms == ["distributed", "cascade"] and spec.runs * spec.cells >= 300
    assert base.safety.require_usv_plan and base.world.uav.model == "quadrotor"
    assert base.world.sensors.estimator == "kalman_disturbance"
    assert base.safety.distance_backoff_m == 0.2 and base.estimation.disturbance_sigma_mps2 == 1.2
    draws = make_draws(spec)
    wind = np.array([d.values["world.wind.mean_mps"] for d in draws])
    current = np.array([d.values["world.sea.current_mps"] for d in draws])
    speed = np.hypot(wind[:, 0], wind[:, 1])
    assert speed.max() <= 12.0 and speed.max() > 11.5 and speed.min() < 0.5
    angles = np.degrees(np.arctan2(wind[:, 1], wind[:, 0])) % 360
    assert np.histogram(angles, bins=8, range=(0, 360))[0].min() > 10  # from every direction
    assert np.hypot(current[:, 0], current[:, 1]).max() <= 1.0
    assert {d.values["world.wind.turbulence"] for d in draws} == {"none", "light", "moderate"}
    seas = [json.dumps(d.values["world.sea"], sort_keys=True) for d in draws]
    expected = [json.dumps(v, sort_keys=True) for v in sea_states.vary["world.sea"].grid[:4]]
    assert sorted(set(seas)) == sorted(expected)  # sea states 0–3 as in sea-states.yaml
    task = make_tasks(spec, draws[:1])[1]
    config = config_for(base, task)
    assert config.estimation.disturbance == "on" and tuple(config.world.sea.current_mps) == \
        tuple(task.draw.values["world.sea.current_mps"])


# ── running ───────────────────────────────────────────────────────────────────────────────

@pytest.mark.slow
def test_serial_process_pool_and_local_cluster_give_the_same_table(tmp_path):
    distributed = pytest.importorskip("distributed")  # the test extra installs it
    spec = write_spec(tmp_path)
    tables = {}
    for name in ("serial", "pool", "cluster"):
        campaign = runner.prepare(spec, tmp_path / name)
        if name == "serial":
            runner.run(campaign, None)
        elif name == "pool":
            with runner.local_pool(2) as pool:
                runner.run(campaign, pool)
        else:
            with distributed.LocalCluster(n_workers=2, threads_per_worker=1,
                                          processes=True, dashboard_address=None) as cluster:
                with runner.dask_executor(cluster.scheduler_address) as executor:
                    runner.run(campaign, executor)
        tables[name] = landing_columns(pq.read_table(tmp_path / name / RESULTS))
    assert len(tables["serial"]["run_id"]) == 4
    assert tables["pool"] == tables["serial"]
    assert tables["cluster"] == tables["serial"]


def test_a_run_that_raises_is_recorded_and_the_others_go_on(tmp_path, monkeypatch):
    import dmpc_codegen.campaign.worker as worker
    real = worker.simulate

    def flaky(config, algorithm, *args, **kwargs):
        if algorithm == "cascade" and config.comms.delay_steps == 0:
            raise RuntimeError("injected failure")
        return real(config, algorithm, *args, **kwargs)

    monkeypatch.setattr(worker, "simulate", flaky)
    spec = write_spec(tmp_path, runs=3, vary="\n  comms.delay_steps: {grid: [0, 1]}")
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["campaign", "run", str(spec), "--out", str(out),
                                       "--workers", "0"])
    assert result.exit_code == 1, result.output
    rows = pq.read_table(out / RESULTS).to_pylist()
    assert len(rows) == 12
    failed = [r for r in rows if r["error"] is not None]
    assert {r["run_id"] for r in failed} == {f"cascade-{i:06d}" for i in range(3)}
    assert all(r["error"] == "RuntimeError: injected failure" for r in failed)
    assert all(r["min_safety_margin_m"] is not None for r in rows if r["error"] is None)


@pytest.mark.slow
def test_resume_after_sigkill_runs_every_landing_exactly_once(tmp_path):
    spec = write_spec(tmp_path, runs=5)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "dmpc_codegen.cli", "campaign", "run", str(spec), "--out",
           str(out), "--workers", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while len(list((out / "runs").glob("*.json"))) < 3 and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the campaign and its worker, mid-run
    proc.wait()
    before = {p.name: p.read_bytes() for p in (out / "runs").glob("*.json")}
    assert 3 <= len(before) < 10
    subprocess.run(cmd + ["--resume"], check=True, capture_output=True, timeout=300)
    rows = pq.read_table(out / RESULTS).to_pylist()
    ids = [r["run_id"] for r in rows]
    assert len(ids) == 10 and len(set(ids)) == 10
    assert all((out / "runs" / name).read_bytes() == data for name, data in before.items())


def test_rerun_without_resume_is_refused(tmp_path):
    spec = write_spec(tmp_path, runs=1, algorithms=("distributed",))
    args = ["campaign", "run", str(spec), "--out", str(tmp_path / "out"), "--workers", "0"]
    assert CliRunner().invoke(main, args).exit_code == 0
    again = CliRunner().invoke(main, args)
    assert again.exit_code == 2 and "--resume" in again.output
    resumed = CliRunner().invoke(main, args + ["--resume"])
    assert resumed.exit_code == 0 and "0 runs finished, 1 already done" in resumed.output




def test_world_seeds_beyond_int64_are_stored_exactly_as_uint64(tmp_path):
    seeds = [2**63, 2**64 - 1]
    spec = write_spec(tmp_path, runs=2, algorithms=("distributed",), base=TINY_BASE,
                      vary=f"\n  world.seed: {{grid: {seeds}}}")
    result = campaign_run(spec, tmp_path / "out")
    assert result.exit_code == 0, result.output
    table = pq.read_table(tmp_path / "out" / RESULTS)
    assert table.column("error").to_pylist() == [None] * 4  # the world flies such seeds
    assert str(table.schema.field("world.seed").type) == "uint64"
    assert table.column("world.seed").to_pylist() == [seeds[0]] * 2 + [seeds[1]] * 2
    assert str(table.schema.field("seed").type) == "uint64"
    runs = {r["run_id"]: r for r in map(json.loads, map(Path.read_text,
                                                        (tmp_path / "out" / "runs").iterdir()))}
    assert table.column("seed").to_pylist() == [runs[i]["seed"] for i in
                                                table.column("run_id").to_pylist()]


def flown_campaign(tmp_path: Path, runs: int = 1) -> tuple[Path, Path]:
    """(spec, folder) of a finished two-algorithm campaign of short landings."""
    spec = write_spec(tmp_path, runs=runs, base=TINY_BASE)
    out = tmp_path / "out"
    result = campaign_run(spec, out)
    assert result.exit_code == 0, result.output
    return spec, out


def landing_record(path: Path) -> dict:
    return {k: v for k, v in json.loads(path.read_text()).items() if not is_timing(k)}


def test_a_damaged_run_record_is_flown_again_on_resume_and_said_so(tmp_path):
    spec, out = flown_campaign(tmp_path)
    truncated, emptied = out / "runs" / "cascade-000000.json", out / "runs" / "distributed-000000.json"
    before = landing_record(truncated)
    truncated.write_text(truncated.read_text()[:40])
    emptied.write_text("")
    resumed = campaign_run(spec, out, "--resume")
    assert resumed.exit_code == 0, resumed.output
    for path in (truncated, emptied):
        assert f"{path}: " in resumed.output
    assert resumed.output.count("damaged run record, flying that run again") == 2
    assert "2 runs finished, 0 already done, 0 raised" in resumed.output
    assert landing_record(truncated) == before  # the same landing, flown again
    rows = pq.read_table(out / RESULTS).to_pylist()
    assert sorted(r["run_id"] for r in rows) == ["cascade-000000", "distributed-000000"]


def report(out: Path):
    return CliRunner().invoke(main, ["campaign", "report", str(out)])


@pytest.mark.parametrize("damage", ["truncated", "missing"])
def test_report_rebuilds_a_damaged_or_missing_results_table_from_the_run_records(tmp_path,
                                                                                damage):
    _, out = flown_campaign(tmp_path)
    table = pq.read_table(out / RESULTS)
    if damage == "truncated":
        (out / RESULTS).write_bytes((out / RESULTS).read_bytes()[:100])
    else:
        (out / RESULTS).unlink()
    made = report(out)
    assert made.exit_code == 0, made.output
    why = "is damaged (" if damage == "truncated" else "is missing:"
    assert f"{out / RESULTS} {why}" in made.output
    assert f"rebuilt from the 2 run records in {out / 'runs'}" in made.output
    rebuilt = pq.read_table(out / RESULTS)
    assert rebuilt.schema == table.schema  # NaN metrics: compare the rows as JSON text
    assert json.dumps(rebuilt.to_pylist()) == json.dumps(table.to_pylist())
    assert "2 runs recorded of the spec's 2" in (out / "report.md").read_text()


def test_report_without_any_finished_run_says_why_and_how_to_fly_them(tmp_path):
    spec = write_spec(tmp_path, runs=1)
    runner.prepare(spec, tmp_path / "out").close()
    line = one_line_error(report(tmp_path / "out"))
    assert f"{RESULTS} is missing and runs/ holds no finished run" in line
    assert f"campaign run SPEC.yaml --out {tmp_path / 'out'} --resume" in line


@pytest.mark.parametrize("text", ["", '{"spec": {"base": "base.ya', "[1, 2]"])
def test_a_damaged_campaign_record_is_a_one_line_error(tmp_path, text):
    spec, out = flown_campaign(tmp_path)
    (out / "campaign.json").write_text(text)
    for result in (campaign_run(spec, out, "--resume"), report(out)):
        line = one_line_error(result)
        assert f"{out / 'campaign.json'}: damaged (" in line and "new --out" in line


def test_resume_after_the_base_scenario_changed_is_refused_naming_the_file(tmp_path):
    spec, out = flown_campaign(tmp_path)
    meta = json.loads((out / "campaign.json").read_text())
    assert meta["base_config"]["duration_s"] == 0.3 and meta["base_digest"] == hashlib.sha256(
        json.dumps(meta["base_config"], sort_keys=True).encode()).hexdigest()
    (out / "runs" / "cascade-000000.json").unlink()
    base = tmp_path / "base.yaml"
    base.write_text(TINY_BASE.replace("duration_s: 0.3", "duration_s: 0.35"))
    line = one_line_error(campaign_run(spec, out, "--resume"))
    assert f"the base scenario {base.resolve()} (or a file it extends) changed" in line
    assert "(duration_s)" in line
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["distributed-000000.json"]
    base.write_text(TINY_BASE)  # restored: the campaign goes on
    assert campaign_run(spec, out, "--resume").exit_code == 0


def test_a_folder_started_before_the_piqp_fallback_keys_existed_resumes(tmp_path):
    """Its campaign.json's base config has no solver.duality_gap_eps, piqp_kkt_solver nor
    problems.<name>.fallback: left null they are the config it flew, not a changed base."""
    spec, out = flown_campaign(tmp_path)
    meta = json.loads((out / "campaign.json").read_text())
    solver = meta["base_config"]["solver"]
    for key in ("duality_gap_eps", "piqp_kkt_solver"):
        solver.pop(key, None)
    for entry in solver["problems"].values():
        for key in ("duality_gap_eps", "piqp_kkt_solver", "fallback"):
            (entry or {}).pop(key, None)
    meta["base_digest"] = hashlib.sha256(
        json.dumps(meta["base_config"], sort_keys=True).encode()).hexdigest()
    (out / "campaign.json").write_text(json.dumps(meta))
    (out / "runs" / "cascade-000000.json").unlink()
    resumed = campaign_run(spec, out, "--resume")
    assert resumed.exit_code == 0, resumed.output
    assert "1 runs finished, 1 already done" in resumed.output


NEW_KEYS = (("landing", "deck_predictor", "ridge"), ("landing", "touchdown_closing_mps"))


def as_before_the_new_keys(out: Path) -> None:
    """Rewrite a flown folder as the code before the NEW_KEYS existed wrote it: its
    campaign.json and run records of configs without them."""
    def without(data: dict) -> dict:
        for *section, key in NEW_KEYS:
            del functools.reduce(dict.__getitem__, section, data)[key]
        return data
    meta = json.loads((out / "campaign.json").read_text())
    meta["base_digest"] = runner.base_digest(without(meta["base_config"]))
    (out / "campaign.json").write_text(json.dumps(meta))
    campaign = runner.open_campaign(out)
    for task in campaign.tasks:
        path = out / "runs" / f"{task.run_id}.json"
        record = json.loads(path.read_text())
        record["config_hash"] = runner.base_digest(
            without(config_for(campaign.base, task).to_dict()))
        path.write_text(json.dumps(record))


def test_a_folder_recorded_before_a_key_existed_resumes_and_replays_at_its_default(tmp_path):
    spec, out = flown_campaign(tmp_path)
    as_before_the_new_keys(out)
    (out / "runs" / "cascade-000000.json").unlink()
    resumed = campaign_run(spec, out, "--resume")
    assert resumed.exit_code == 0, resumed.output
    assert "1 runs finished, 1 already done" in resumed.output
    for run in ("distributed-000000", "cascade-000000"):  # recorded before, and after, resume
        again, _ = replay(runner.open_campaign(out), run, plots=False)
        assert again.summary["steps"] == landing_record(out / "runs" / f"{run}.json")["steps"]


def test_a_key_absent_from_the_record_but_set_off_its_default_is_refused_naming_it(tmp_path):
    spec, out = flown_campaign(tmp_path)
    as_before_the_new_keys(out)
    (tmp_path / "base.yaml").write_text(
        TINY_BASE + "landing:\n  deck_predictor:\n    ridge: 1.0e-4\n")
    (out / "runs" / "cascade-000000.json").unlink()
    line = one_line_error(campaign_run(spec, out, "--resume"))
    # Only the key off its default: landing.touchdown_closing_mps, absent too, is at its own.
    assert "changed since the campaign started (landing.deck_predictor.ridge);" in line


def test_replay_refuses_a_run_whose_record_flew_another_config(tmp_path):
    """A folder resumed with an edited base before resumes were checked: a record of the
    edited world next to the stored base. Replay must not fly the stored one as that run."""
    spec, out = flown_campaign(tmp_path)
    (tmp_path / "base.yaml").write_text(TINY_BASE.replace("duration_s: 0.3", "duration_s: 0.35"))
    other = tmp_path / "other"
    assert campaign_run(spec, other).exit_code == 0
    mixed = out / "runs" / "cascade-000000.json"
    mixed.write_bytes((other / "runs" / mixed.name).read_bytes())
    with pytest.raises(SpecError, match="^cascade-000000: its record flew config .* replay "
                                        "would not reproduce it"):
        replay(runner.open_campaign(out), "cascade-000000", plots=False)
    again, _ = replay(runner.open_campaign(out), "distributed-000000", plots=False)
    assert again.summary["steps"] == landing_record(out / "runs" / "distributed-000000.json")[
        "steps"]


def test_a_second_campaign_process_on_a_folder_is_refused_naming_the_holder(tmp_path):
    spec, out = flown_campaign(tmp_path)
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time\nfrom dmpc_codegen.campaign import runner\n"
         "c = runner.prepare(sys.argv[1], sys.argv[2], resume=True)\nprint('locked', "
         "flush=True)\ntime.sleep(120)", str(spec), str(out)],
        stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        assert holder.stdout.readline().strip() == "locked"
        line = one_line_error(campaign_run(spec, out, "--resume"))
        assert line == (f"Error: {out}: in use by another campaign process (pid {holder.pid}); "
                        "wait for it to end or stop it, then --resume")
    finally:
        holder.kill()
        holder.wait()
    resumed = campaign_run(spec, out, "--resume")  # a killed holder leaves no stale lock
    assert "0 runs finished, 2 already done" in resumed.output


def test_replay_reproduces_the_recorded_summary_and_report_lists_it(tmp_path):
    spec = write_spec(tmp_path, runs=2)
    campaign = runner.prepare(spec, tmp_path / "out")
    runner.run(campaign, None)
    recorded = {r["run_id"]: r for r in pq.read_table(tmp_path / "out" / RESULTS).to_pylist()}
    result, run_dir = replay(runner.open_campaign(tmp_path / "out"), "cascade-000001",
                             plots=False)
    summary = json.loads((run_dir / "summary.json").read_text())
    row = recorded["cascade-000001"]
    for key in ("landed", "safety_violation_steps", "min_safety_margin_m", "steps",
                "messages_lost", "touchdown_distance_m"):
        assert summary[key] == row[key], key
    report = write_report(runner.open_campaign(tmp_path / "out")).read_text()
    assert "## Paired comparison" in report
    for algorithm in ("distributed", "cascade"):  # the table's rates, from the rows
        runs = [r for r in recorded.values() if r["algorithm"] == algorithm]
        landed = sum(bool(r["landed"]) for r in runs)
        unsafe = sum(r["safety_violation_steps"] > 0 for r in runs)
        assert f"| {algorithm} | 2 | {wilson(landed, 2)} | {wilson(unsafe, 2)} | 0 |" in report
    for run in recorded:
        assert f"`dmpc-codegen campaign replay {tmp_path / 'out'} {run}`" in report
    plots = re.findall(r"\]\((plots/[^)]+\.png)\)", report)
    assert plots[-1] == "plots/distributions.png" and len(plots) == 5  # + one per drawn column
    for plot in plots:  # every linked figure is a real image with something drawn in it
        image = plt.imread(tmp_path / "out" / plot)
        assert image.ndim == 3 and len(np.unique(image.reshape(-1, image.shape[2]), axis=0)) > 2


def _sigint_default() -> None:
    # A background job (`cmd &` in a script) starts with SIGINT ignored; a terminal's does not.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
@pytest.mark.parametrize("when", ["workers starting", "runs finishing"])
def test_review9_ctrl_c_is_interrupted_exit_130_without_tracebacks_keeping_finished_runs(
        tmp_path, when):
    """Review finding 9: Ctrl-C printed the workers' KeyboardInterrupt tracebacks (workers
    still importing: the campaign is recorded, its workers were spawned ms later and import
    for seconds; or once runs are finishing)."""
    spec = write_spec(tmp_path, runs=8)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "dmpc_codegen.cli", "campaign", "run",
                             str(spec), "--out", str(out), "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=_sigint_default)
    ready = (lambda: (out / "campaign.json").exists()) if when == "workers starting" else \
        (lambda: bool(list((out / "runs").glob("*.json"))))
    deadline = time.monotonic() + 180
    while not ready() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.0 if when == "workers starting" else 0.0)
    os.killpg(proc.pid, signal.SIGINT)  # a terminal's Ctrl-C: the campaign and its workers
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert "Interrupted" in err.strip().splitlines()[-1]
    kept = {p.stem for p in (out / "runs").glob("*.json")}
    assert len(kept) < 16
    assert {r["run_id"] for r in pq.read_table(out / RESULTS).to_pylist()} == kept


# ── compiled backend: one solver set per distinct set of QPs ─────────────────────────────

QP_GRID = """
  cost.input_weight: {grid: [0.1, 0.2]}
  initial.usv.position: {uniform: [[-3.0, -3.0], [3.0, 3.0]]}
  comms.delay_steps: {choice: [0, 1]}"""
THETA_ONLY = """
  usv.desired_velocity: {uniform: [[-1.5, -1.5], [1.5, 1.5]]}
  initial.usv.position: {uniform: [[-3.0, -3.0], [3.0, 3.0]]}"""
SMALL_N10 = SMALL_BASE.replace("horizon: 20", "horizon: 10")


def fingerprints(config, solvers) -> dict:
    return {(p, n): qp_fingerprint(build_problem(p, config, n)) for p, n in solvers}


def test_fingerprint_a_key_only_in_theta_makes_one_solver_set(tmp_path):
    spec = write_spec(tmp_path, runs=3, algorithms=("centralized", "distributed"),
                      vary=THETA_ONLY, base=SMALL_N10)
    campaign = runner.prepare(spec, tmp_path / "out")
    configs = [config_for(campaign.base, t) for t in campaign.tasks]
    hashes = {config_hash(c) for c in configs}
    assert len(hashes) == 3  # the varied key is in a QP section: three config hashes …
    (only,) = solver_sets(campaign.base, campaign.tasks, campaign.spec.algorithms)
    assert only.runs == 6 and only.config_hashes == hashes  # … but one set of QPs
    assert only.solvers == {(p, 10) for p in ("centralized", "vertical", "distributed_uav",
                                              "distributed_usv")}
    # Independently: every draw's QPs have the same fingerprints (θ carries the velocity).
    assert all(fingerprints(c, only.solvers) == fingerprints(configs[0], only.solvers)
               for c in configs)
    place = runner.solver_place(campaign, tmp_path / "root", [only])
    assert {place.folder(c) for c in configs} == {(tmp_path / "root" / only.hash).resolve()}


@pytest.mark.parametrize("vary, distinct", [
    ("\n  horizon: {grid: [10, 12]}", 2),
    (QP_GRID.replace("[0.1, 0.2]", "[0.1, 0.2, 0.1]"), 2),
])
def test_fingerprint_a_key_that_shapes_the_qp_makes_one_set_per_value(tmp_path, vary, distinct):
    spec = write_spec(tmp_path, runs=2, algorithms=("centralized",), vary=vary, base=SMALL_N10)
    campaign = runner.prepare(spec, tmp_path / "out")
    sets = solver_sets(campaign.base, campaign.tasks, campaign.spec.algorithms)
    assert len(sets) == distinct and sum(s.runs for s in sets) == len(campaign.tasks)
    prints = [fingerprints(s.config, s.solvers) for s in sets]
    assert prints[0] != prints[1] and len({s.hash for s in sets}) == distinct
    # A set's key depends on its config and the spec, not on which runs are pending
    # (--resume, --limit, replay find the same folder).
    for task in campaign.tasks:
        (alone,) = solver_sets(campaign.base, [task], campaign.spec.algorithms)
        (mine,) = [s for s in sets if alone.requests <= s.requests]
        assert alone.hash == mine.hash


def test_a_worker_without_its_solver_set_records_how_to_get_it(tmp_path):
    spec = write_spec(tmp_path, runs=1, algorithms=("centralized",))
    campaign = runner.prepare(spec, tmp_path / "out")
    sets = solver_sets(campaign.base, campaign.tasks, campaign.spec.algorithms)
    place = runner.solver_place(campaign, tmp_path / "elsewhere", sets)
    record = run_one(campaign.base, campaign.tasks[0], "compiled", place)
    error = record.error
    folder = tmp_path / "elsewhere" / sets[0].hash
    assert error.startswith("MissingSolversError: worker ") and "\n" not in error
    assert f"no compiled centralized_N20, vertical_N20 in {folder}" in error
    assert f"`dmpc-codegen campaign solvers {spec} --solver-dir {tmp_path / 'elsewhere'}`" in error
    assert record.metrics == {}  # no landing happened, none is recorded


@pytest.mark.slow
def test_compiled_campaign_generates_each_solver_set_once_and_lands_like_python(tmp_path,
                                                                                monkeypatch):
    import dmpc_codegen.codegen.pipeline as pipeline
    generated = []
    real = pipeline.generate_solvers

    def counting(config, requests, out_dir, **options):
        generated.append((Path(out_dir).name, sorted(requests)))
        return real(config, requests, out_dir, **options)

    monkeypatch.setattr(pipeline, "generate_solvers", counting)
    spec = write_spec(tmp_path, runs=2, algorithms=("centralized",), vary=QP_GRID, base=SMALL_N10)
    out = tmp_path / "compiled"
    args = ["campaign", "run", str(spec), "--backend", "compiled"]
    result = CliRunner().invoke(main, args + ["--out", str(out), "--workers", "0"])
    assert result.exit_code == 0, result.output
    sets = sorted(p.name for p in (out / "solvers").iterdir())
    assert sorted(name for name, _ in generated) == sets and len(sets) == 2
    assert all(req == [("centralized", 10), ("vertical", 10)] for _, req in generated)
    planned = {s.hash: s for s in runner.spec_solver_sets(spec)}
    assert sorted(planned) == sets
    for name in sets:
        for solver in ("centralized_N10", "vertical_N10"):
            manifest = json.loads((out / "solvers" / name / solver / "manifest.json").read_text())
            assert manifest["config_hash"] in planned[name].config_hashes
    # What a node without the shared folder runs: the same sets, found up to date here.
    made = CliRunner().invoke(main, ["campaign", "solvers", str(spec), "--solver-dir",
                                     str(out / "solvers"), "--jobs", "1"])
    assert made.exit_code == 0, made.output
    assert "2 solver sets" in made.output and "up to date" in made.output
    assert f"4 solvers ready in {out / 'solvers'}" in made.output
    # A worker process finds the sets through --solver-dir (up to date: nothing rebuilt).
    pooled = tmp_path / "pooled"
    result = CliRunner().invoke(main, args + ["--out", str(pooled), "--workers", "1",
                                              "--solver-dir", str(out / "solvers")])
    assert result.exit_code == 0, result.output
    python = tmp_path / "python"
    assert CliRunner().invoke(main, ["campaign", "run", str(spec), "--out", str(python),
                                     "--workers", "0"]).exit_code == 0
    compiled, pooled_rows, reference = (pq.read_table(d / RESULTS).to_pylist()
                                        for d in (out, pooled, python))
    assert len(compiled) == 4 and all(r["error"] is None for r in compiled + pooled_rows)
    assert landing_columns(pq.read_table(pooled / RESULTS)) == \
        landing_columns(pq.read_table(out / RESULTS))
    for mine, theirs in zip(compiled, reference):
        assert mine["backend"] == "compiled" and theirs["backend"] == "python"
        for key in ("landed", "safety_violation_steps", "steps", "messages_lost"):
            assert mine[key] == theirs[key], key
        assert mine["min_safety_margin_m"] == pytest.approx(theirs["min_safety_margin_m"],
                                                            abs=1e-6)
    again, _ = replay(runner.open_campaign(out), compiled[1]["run_id"], "compiled",
                      plots=False)  # the campaign's own solver set, found up to date
    assert again.summary["min_safety_margin_m"] == compiled[1]["min_safety_margin_m"]
    assert sorted(p.name for p in (out / "solvers").iterdir()) == sets


def test_discrete_factor_bins_follow_the_spec_order():
    labels, index = factor_bins(["b", "a", "c", "a", None], False, order=["c", "zz", "a", "b"])
    assert labels == ["c", "a", "b"] and index == [2, 1, 0, 1, -1]
    spec = parse_spec({"base": "x", "algorithms": ["cascade"], "runs": 1, "vary": {
        "world.sea": {"grid": [{"significant_wave_height_m": 1.9}, {"significant_wave_height_m": 0.0}]}}})
    assert listed_levels(spec, "world.sea") == ['{"significant_wave_height_m": 1.9}',
                                                 '{"significant_wave_height_m": 0.0}']


def test_a_resumed_campaign_progress_bar_counts_the_finished_runs_and_ends_full(tmp_path):
    spec = write_spec(tmp_path, runs=3, algorithms=("distributed",), base=TINY_BASE)
    assert campaign_run(spec, tmp_path / "out", "--limit", "1").exit_code == 0
    result = CliRunner().invoke(main, ["campaign", "run", str(spec), "--out",
                                       str(tmp_path / "out"), "--workers", "0", "--resume"])
    assert result.exit_code == 0, result.output
    bars = re.findall(r"(\d+)/3 \[", result.stderr if hasattr(result, "stderr") else
                      result.output)
    assert bars[-1] == "3"  # the one finished before counts: 3 of 3, not 2 of 3


def test_list_valued_summary_fields_become_one_column_per_entry():
    from dmpc_codegen.campaign.store import flatten

    flat = flatten({"disturbance_estimate": {"uav": {"final": [0.5, -0.25, 0.0]}},
                    "landed": True, "iteration_ms": {"median": 1.0}, "world": {"seed": 3}})
    assert flat == {"disturbance_estimate.uav.final[0]": 0.5,
                    "disturbance_estimate.uav.final[1]": -0.25,
                    "disturbance_estimate.uav.final[2]": 0.0, "landed": True,
                    "iteration_ms.median": 1.0}


def test_compile_jobs_are_the_local_workers_asked_for_never_more_than_the_cores():
    from dmpc_codegen.campaign.solvers import compile_jobs
    assert [compile_jobs(w, cores=4) for w in (None, 0, 1, 3, 4, 16)] == [4, 1, 1, 3, 4, 4]


@pytest.mark.parametrize("args, jobs", [
    (["--workers", "16"], 2),  # was 16 compiles at once on a 2-core host
    (["--workers", "1"], 1),
    (["--workers", "0"], 1),
    (["--scheduler", "tcp://127.0.0.1:1"], 2),  # the cluster's workers do not compile here
    (["--scheduler", "tcp://127.0.0.1:1", "--workers", "1"], 1),
])
def test_campaign_run_compiles_at_most_this_hosts_cores_at_a_time(tmp_path, monkeypatch, args,
                                                                  jobs):
    import contextlib

    import dmpc_codegen.cli.campaign as campaign_cli
    monkeypatch.setattr(campaign_cli, "available_cores", lambda: 2)
    monkeypatch.setattr("dmpc_codegen.campaign.solvers.available_cores", lambda: 2)
    monkeypatch.setattr(runner, "local_pool", lambda workers: contextlib.nullcontext())
    monkeypatch.setattr(runner, "dask_executor", lambda address: contextlib.nullcontext())
    seen = {}

    def fake_run(prepared, pool, backend, solver_dir, **kwargs):
        seen["jobs"] = kwargs["jobs"]
        return runner.Outcome(0, 0, 0, 0, 0)
    monkeypatch.setattr(runner, "run", fake_run)
    spec = write_spec(tmp_path, runs=1, algorithms=("distributed",), base=TINY_BASE)
    result = CliRunner().invoke(main, ["campaign", "run", str(spec), "--out",
                                       str(tmp_path / "out"), "--backend", "compiled", *args])
    assert result.exit_code == 0, result.output
    assert seen["jobs"] == jobs


def test_wind_cell_campaigns_draw_only_their_cells():
    """wind-10 (9–11 m/s, moderate), wind-strong (10–14 m/s, moderate, the limit as the paired
    factor) and wind-calm (sea state 0, ≤ 10 m/s): every draw inside the cell it reports,
    the estimate on, from every direction."""
    cells = {"wind-10.yaml": (9.0, 11.0, {"moderate"}), "wind-strong.yaml": (10.0, 14.0, {"moderate"}),
             "wind-calm.yaml": (0.0, 10.0, {"none", "light", "moderate"})}
    for name, (low, high, turbulence) in cells.items():
        spec, base = shipped_spec(name)
        assert spec.algorithms == ["distributed", "cascade"] and spec.runs >= 60, name
        draws = make_draws(spec)
        wind = np.array([d.values["world.wind.mean_mps"] for d in draws])
        speed = np.hypot(wind[:, 0], wind[:, 1])
        assert low <= speed.min() and speed.max() <= high, name
        angles = np.degrees(np.arctan2(wind[:, 1], wind[:, 0])) % 360
        assert np.histogram(angles, bins=4, range=(0, 360))[0].min() > 5, name
        assert {d.values["world.wind.turbulence"] for d in draws} == turbulence, name
        assert {d.values["estimation.disturbance"] for d in draws} == {"on"}, name
    calm, _ = shipped_spec("wind-calm.yaml")
    assert {d.values["world.sea"]["significant_wave_height_m"] for d in make_draws(calm)} == {0.0}
    strong, _ = shipped_spec("wind-strong.yaml")
    assert strong.compare == {"safety.max_wind_mps": [None, 35.0]}
    assert {d.values["safety.max_wind_hold_s"] for d in make_draws(strong)} == {10.0}


def test_finished_records_are_the_folders_runs_that_flew_to_their_end(tmp_path):
    """What the scripts' tables count (scripts/wind_bins.py, deck_campaign_table.py,
    compare_campaigns.py): a run recorded with its error and an unreadable record are not."""
    _, out = flown_campaign(tmp_path, runs=2)
    assert [r.run_id for r in runner.finished_records(out)] == [
        "cascade-000000", "distributed-000000", "cascade-000001", "distributed-000001"]
    failed = out / "runs" / "cascade-000001.json"
    record = json.loads(failed.read_text())
    failed.write_text(json.dumps({**record, "error": "SolverError: boom"}))
    (out / "runs" / "distributed-000000.json").write_text("{")
    assert [r.run_id for r in runner.finished_records(out)] == [
        "cascade-000000", "distributed-000001"]
