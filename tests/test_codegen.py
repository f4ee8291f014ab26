"""Generated embedded solvers: build offline, link together, agree with the interpreted backend.

One module-scoped generation compiles every problem at a small horizon (≈15 s on 2 cores);
the other tests reuse it, or copy a folder when they need to break it.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from dmpc_codegen.backends import SolveStatus, make_solver
from dmpc_codegen.backends.compiled import CompiledSolver
from dmpc_codegen.codegen import generate_solvers, wanted_manifest
from dmpc_codegen.codegen.build import BUILD_DIR, extension_path
from dmpc_codegen.codegen.ownership import claim_output_dir
from dmpc_codegen.codegen.pipeline import compile_solver, is_up_to_date
from dmpc_codegen.config import SolverParams, config_from_dict, config_hash, load_config
from dmpc_codegen.errors import ArtifactError, CodegenError, ManifestMismatchError
from dmpc_codegen.problems import PROBLEM_NAMES, build_problem
from dmpc_codegen.safety import landing_allowed

N = 8
REPO = Path(__file__).resolve().parents[1]
CONFIG = load_config(REPO / "configs" / "paper.yaml")

pytestmark = [pytest.mark.skipif(shutil.which("cmake") is None, reason="needs CMake"),
              pytest.mark.slow]


def source_hashes(out_dir: Path) -> dict[str, tuple[str, int]]:
    """sha256 and mtime of every generated file (build trees excluded)."""
    hashes = {}
    for path in sorted(out_dir.rglob("*")):
        rel = path.relative_to(out_dir)
        if path.is_file() and BUILD_DIR not in rel.parts:
            hashes[rel.as_posix()] = (hashlib.sha256(path.read_bytes()).hexdigest(),
                                      path.stat().st_mtime_ns)
    return hashes


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = tmp_path_factory.mktemp("generated")
    lines: list[str] = []
    results = generate_solvers(CONFIG, [(name, N) for name in PROBLEM_NAMES], out, jobs=2,
                               report=lines.append)
    return out, results, lines


def theta_sequence(qp, count: int, seed: int) -> list[np.ndarray]:
    """A walk of θ near the nominal one, then wide random draws (constraints active)."""
    rng = np.random.default_rng(seed)
    layout = qp.theta_layout
    thetas = []
    nominal = qp.nominal_theta()
    for k in range(count):
        if qp.name == "vertical":
            d = np.abs(np.linspace(rng.uniform(0, 5), rng.uniform(0, 3), N + 1))
            x0 = [rng.uniform(0.2, 6), rng.uniform(-1.0, 0.5)]
            thetas.append(qp.pack_theta(x0=np.array(x0), d=d,
                                        b=landing_allowed(d, CONFIG.safety).astype(float)))
        elif k < count // 2:
            thetas.append(nominal + rng.normal(0, 0.05 * (k + 1), nominal.size))
        else:
            thetas.append(rng.normal(0, 3, layout.size))
    return thetas


def test_generate_reports_progress_and_links_all_solvers(generated):
    out, results, lines = generated
    assert [r.folder.name for r in results] == [f"{name}_N{N}" for name in PROBLEM_NAMES]
    assert not any(r.skipped for r in results)
    done = [line for line in lines if line.startswith("[")]
    assert len(done) == len(PROBLEM_NAMES) and done[-1].startswith(f"[{len(PROBLEM_NAMES)}/")
    assert "7 of 7 solvers solved" in lines[-1]
    # The multi-solver program links all seven prefixed solvers into one binary.
    program = out / BUILD_DIR / "dmpc_multi_solver_test"
    run = subprocess.run([str(program)], capture_output=True, text=True, check=True)
    assert run.stdout.count("status 1") == len(PROBLEM_NAMES)
    manifest = json.loads((out / f"vertical_N{N}" / "manifest.json").read_text())
    assert manifest["problem"] == "vertical" and manifest["horizon"] == N
    assert manifest["p_depends_on_theta"] and manifest["osqp_parameters"] == "matrices"
    assert manifest["config_hash"] == config_hash(CONFIG)
    assert manifest["theta_layout"][1] == {"name": "d", "offset": 2, "shape": [N + 1]}
    assert manifest["solver_settings"]["eps_abs"] == CONFIG.solver.eps_abs
    assert set(manifest["versions"]) == {"casadi", "osqp", "templates"}
    assert manifest["dimensions"]["n"] == build_problem("vertical", CONFIG, N).n


@pytest.mark.parametrize("name", PROBLEM_NAMES)
def test_compiled_agrees_with_interpreted(generated, name):
    out, _, _ = generated
    qp = build_problem(name, CONFIG, N)
    interpreted = make_solver("python", qp, CONFIG.solver)
    compiled = make_solver("compiled", qp, CONFIG.solver, generated_dir=out)
    assert compiled.backend == "compiled"
    tol = 10 * max(CONFIG.solver.eps_abs, CONFIG.solver.eps_rel)
    for theta in theta_sequence(qp, 12, seed=PROBLEM_NAMES.index(name)):
        a, b = interpreted.solve(theta), compiled.solve(theta)
        assert b.status == a.status
        assert b.solve_time_s > 0 and b.iterations > 0
        if a.ok:
            scale = 1 + np.abs(a.z).max()
            assert np.abs(a.z - b.z).max() <= tol * scale
        else:
            assert b.z is None


def test_c_test_programs_build_with_wall_werror_and_run(generated):
    out, _, _ = generated
    for name in PROBLEM_NAMES:
        folder = out / f"{name}_N{N}"
        prefix = json.loads((folder / "manifest.json").read_text())["symbol_prefix"]
        commands = json.loads((folder / BUILD_DIR / "compile_commands.json").read_text())
        assert len(commands) > 10
        for entry in commands:
            assert "-Wall" in entry["command"] and "-Werror" in entry["command"], entry["file"]
        test_c = [e for e in commands if e["file"].endswith(f"{prefix}test.c")][0]["command"]
        assert "-Wextra" in test_c
        run = subprocess.run([str(folder / BUILD_DIR / f"{prefix}test")], capture_output=True,
                             text=True)
        assert run.returncode == 0, run.stdout
        assert f"{name} N={N}: flag 0 status 1" in run.stdout


def assert_prefixed_and_static(folder: Path) -> None:
    """Every global symbol of the folder's library carries its prefix; nothing allocates."""
    prefix = json.loads((folder / "manifest.json").read_text())["symbol_prefix"]
    library = folder / BUILD_DIR / f"lib{prefix}solver.a"
    defined = subprocess.run(["nm", "-g", "--defined-only", str(library)], check=True,
                             capture_output=True, text=True).stdout
    globals_ = [line.split()[-1] for line in defined.splitlines() if len(line.split()) == 3]
    assert globals_ and all(s.startswith(prefix) for s in globals_), \
        [s for s in globals_ if not s.startswith(prefix)]
    undefined = subprocess.run(["nm", "-u", str(library)], check=True, capture_output=True,
                               text=True).stdout.split()
    assert not {"malloc", "calloc", "realloc", "free"} & set(undefined)


@pytest.mark.skipif(shutil.which("nm") is None, reason="needs nm")
def test_every_symbol_is_prefixed_and_nothing_allocates(generated):
    out, _, _ = generated
    for name in PROBLEM_NAMES:
        assert_prefixed_and_static(out / f"{name}_N{N}")


def test_regeneration_is_skipped_and_byte_identical(generated):
    out, _, _ = generated
    before = source_hashes(out)
    assert any(key.endswith("_osqp_workspace.c") for key in before)
    lines: list[str] = []
    again = generate_solvers(CONFIG, [(name, N) for name in PROBLEM_NAMES], out, jobs=2,
                             report=lines.append)
    assert all(r.skipped for r in again)
    assert sum("up to date" in line for line in lines) == len(PROBLEM_NAMES)
    assert source_hashes(out) == before  # not even rewritten
    forced = generate_solvers(CONFIG, [("vertical", N), ("inner_v", N)], out, force=True,
                              jobs=2)
    assert not any(r.skipped for r in forced)
    after = source_hashes(out)
    assert {k: v[0] for k, v in after.items()} == {k: v[0] for k, v in before.items()}
    for text in (out / f"vertical_N{N}").glob("*.[ch]"):
        assert str(out) not in text.read_text()  # no absolute paths
        assert " 2026" not in text.read_text() and "autogenerated by OSQP on" not in text.read_text()


def test_changed_config_is_detected(generated):
    out, _, _ = generated
    changed = config_from_dict({"cost": {"input_weight": 0.2}})
    qp = build_problem("distributed_uav", changed, N)
    folder = out / f"distributed_uav_N{N}"
    assert not is_up_to_date(folder, wanted_manifest(qp, changed.solver,
                                                     config_hash_=config_hash(changed)))
    qp_same = build_problem("distributed_uav", CONFIG, N)
    assert is_up_to_date(folder, wanted_manifest(qp_same, CONFIG.solver,
                                                 config_hash_=config_hash(CONFIG)))
    with pytest.raises(ManifestMismatchError, match="the QP differs .*config changed"):
        CompiledSolver(qp, changed.solver, generated_dir=out)
    # A change that leaves this QP alone (the inner problems' weights) is no reason to rebuild.
    other = CONFIG.with_overrides({"inner.v.state_weights": [5.0, 1.0]})
    assert config_hash(other) != config_hash(CONFIG)
    qp_other = build_problem("distributed_uav", other, N)
    assert is_up_to_date(folder, wanted_manifest(qp_other, other.solver,
                                                 config_hash_=config_hash(other)))


def test_mismatched_manifest_is_refused(generated, tmp_path):
    out, _, _ = generated
    qp = build_problem("vertical", CONFIG, N)
    with pytest.raises(ManifestMismatchError, match=r"horizon is 8, wanted 9"):
        CompiledSolver(build_problem("vertical", CONFIG, N + 1), CONFIG.solver,
                       folder=out / f"vertical_N{N}")
    with pytest.raises(ManifestMismatchError, match=r"problem is 'vertical', wanted 'inner_v'"):
        CompiledSolver(build_problem("inner_v", CONFIG, N), CONFIG.solver,
                       folder=out / f"vertical_N{N}")
    with pytest.raises(ManifestMismatchError, match=r"solver settings differ: eps_abs=0.001 "
                                                    r"\(wanted 1e-05\)"):
        CompiledSolver(qp, SolverParams(eps_abs=1e-5), generated_dir=out)
    stale = tmp_path / "stale" / f"vertical_N{N}"
    stale.mkdir(parents=True)
    manifest = json.loads((out / f"vertical_N{N}" / "manifest.json").read_text())
    manifest["versions"]["templates"] = "0" * 64
    (stale / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ManifestMismatchError, match="other dmpc-codegen templates"):
        CompiledSolver(qp, CONFIG.solver, folder=stale)
    with pytest.raises(ManifestMismatchError, match="no manifest.json .*dmpc-codegen generate "
                                                    "--config .* --problem vertical --horizon 8"):
        CompiledSolver(qp, CONFIG.solver, generated_dir=tmp_path)


def test_solvers_sharing_a_workspace_keep_their_own_warm_start(generated):
    out, _, _ = generated
    qp = build_problem("distributed_usv", CONFIG, N)
    compiled = [CompiledSolver(qp, CONFIG.solver, generated_dir=out) for _ in range(2)]
    interpreted = [make_solver("python", qp, CONFIG.solver) for _ in range(2)]
    thetas = theta_sequence(qp, 6, seed=7)
    tol = 10 * max(CONFIG.solver.eps_abs, CONFIG.solver.eps_rel)
    for k, theta in enumerate(thetas):
        for i in range(2):  # interleaved: each object takes the workspace over every solve
            th = theta if i == 0 else thetas[-1 - k]
            a, b = interpreted[i].solve(th), compiled[i].solve(th)
            assert a.status == b.status == SolveStatus.SOLVED
            assert np.abs(a.z - b.z).max() <= tol * (1 + np.abs(a.z).max())


def test_a_cold_start_solves_like_the_first_solve(generated):
    out, _, _ = generated
    qp = build_problem("distributed_uav", CONFIG, N)
    thetas = theta_sequence(qp, 4, seed=5)
    solver = CompiledSolver(qp, CONFIG.solver, generated_dir=out)
    first = solver.solve(thetas[-1])
    for theta in thetas[:-1]:
        solver.solve(theta)
    repeat = solver.solve(thetas[-1])  # warm-started at its own solution: at once
    solver.cold_start()
    cold = solver.solve(thetas[-1])
    # From x = 0, y = 0 again: the first solve's iterations (ρ as adapted since: its z to
    # tolerance), not a warm-started one's.
    assert cold.iterations > repeat.iterations
    assert abs(cold.iterations - first.iterations) <= 10
    assert np.abs(cold.z - first.z).max() <= 1e-2 * (1 + np.abs(first.z).max())


@pytest.mark.parametrize("name", ["distributed_uav", "vertical"])
def test_shifted_warm_start_matches_interpreted(generated, name):
    out, _, _ = generated
    qp = build_problem(name, CONFIG, N)
    interpreted = make_solver("python", qp, CONFIG.solver)
    compiled = make_solver("compiled", qp, CONFIG.solver, generated_dir=out)
    tol = 10 * max(CONFIG.solver.eps_abs, CONFIG.solver.eps_rel)
    for theta in theta_sequence(qp, 6, seed=11):
        for solver in (interpreted, compiled):
            solver.shift_warm_start(1)
        a, b = interpreted.solve(theta), compiled.solve(theta)
        assert a.status == b.status and abs(a.iterations - b.iterations) <= 5
        if a.ok:
            assert np.abs(a.z - b.z).max() <= tol * (1 + np.abs(a.z).max())


@pytest.mark.parametrize("algorithm", ["centralized", "distributed", "cascade"])
def test_closed_loop_is_the_same_on_both_backends(generated, algorithm):
    """The agents run the same landing whether their QPs are solved by OSQP or by the C."""
    from dmpc_codegen.sim.simulator import simulate

    out, _, _ = generated
    config = CONFIG.with_overrides({"horizon": N, "outer_horizon": N, "inner_horizon": N,
                                    "outer_period": 2, "duration_s": 1.5})
    runs = {b: simulate(config, algorithm, b, solver_dir=out) for b in ("python", "compiled")}
    keys = ("uav_x", "uav_y", "uav_h", "usv_x", "usv_y")
    python, compiled = runs["python"].rows, runs["compiled"].rows
    assert len(python) == len(compiled) > 20
    for a, b in zip(python, compiled):
        for key in keys:
            assert abs(a[key] - b[key]) <= 1e-6, (a["step"], key)


def test_compiler_failure_surfaces_the_error(generated, tmp_path):
    out, _, _ = generated
    folder = tmp_path / f"inner_v_N{N}"
    shutil.copytree(out / f"inner_v_N{N}", folder, ignore=shutil.ignore_patterns(BUILD_DIR))
    source = folder / f"inner_v_n{N}_solver.c"
    source.write_text(source.read_text() + "\n#error deliberately broken\n")
    with pytest.raises(CodegenError, match="CMake build failed \\(exit status [1-9]") as info:
        compile_solver(folder)
    assert "deliberately broken" in str(info.value)
    assert "deliberately broken" in info.value.output
    assert (folder / BUILD_DIR / "dmpc_build.log").is_file()


def test_float_solver(tmp_path):
    qp = build_problem("inner_v", CONFIG, N)
    results = generate_solvers(CONFIG, [("inner_v", N)], tmp_path, use_float=True, jobs=2)
    assert results[0].manifest["precision"] == "float"
    assert "typedef float inner_v_n8_real;" in (tmp_path / f"inner_v_N{N}" /
                                                f"inner_v_n{N}_solver.h").read_text()
    compiled = CompiledSolver(qp, CONFIG.solver, generated_dir=tmp_path)
    interpreted = make_solver("python", qp, CONFIG.solver)
    for theta in theta_sequence(qp, 6, seed=3):
        a, b = interpreted.solve(theta), compiled.solve(theta)
        assert b.status == SolveStatus.SOLVED and b.z.dtype == np.float64
        # At eps 1e-3 both stop well off the optimum (0.1–0.5 in z here), the float build
        # earlier (no duality-gap criterion): their objectives agree to 1 %; the solutions'
        # agreement at a tolerance that resolves them is the test below.
        assert abs(a.objective - b.objective) <= 1e-2 * (1 + abs(a.objective))
    with pytest.raises(ManifestMismatchError, match="precision is 'float', wanted 'double'"):
        CompiledSolver(qp, CONFIG.solver, generated_dir=tmp_path, precision="double")


@pytest.mark.parametrize("name", ["vertical", "distributed_uav"])
def test_float_build_solves_within_one_percent_of_the_double_build(tmp_path, name):
    """A float (OSQP_USE_FLOAT) build solves every θ of a walk, warm-started like a vehicle,
    to within 1 % of the solution's scale of the double build: at eps 1e-5 both stop near the
    optimum, so the gap is the precision's (measured ≤ 0.5 %). OSQP's duality-gap criterion,
    which a float workspace cannot meet, is off in float builds (problem (2) ran to max_iter)."""
    config = CONFIG.with_overrides({"solver.eps_abs": 1e-5, "solver.eps_rel": 1e-5})
    qp = build_problem(name, config, N)
    solvers = {}
    for precision in ("double", "float"):
        generate_solvers(config, [(name, N)], tmp_path / precision,
                         use_float=precision == "float", c_test=False)
        solvers[precision] = CompiledSolver(qp, config.solver, generated_dir=tmp_path / precision)
    for theta in theta_sequence(qp, 12, seed=3):
        double, single = (solvers[p].solve(theta) for p in ("double", "float"))
        assert double.status == single.status == SolveStatus.SOLVED
        assert np.abs(single.z - double.z).max() <= 1e-2 * (1 + np.abs(double.z).max())
    if shutil.which("nm") is not None:
        assert_prefixed_and_static(tmp_path / "float" / f"{name}_N{N}")
    generate_solvers(config, [(name, N)], tmp_path / "again", use_float=True, c_test=False)
    again, first = (source_hashes(tmp_path / d / f"{name}_N{N}") for d in ("again", "float"))
    assert {k: v[0] for k, v in again.items()} == {k: v[0] for k, v in first.items()}


def test_bandwidth_reads_the_workspace_sizes_of_every_generated_solver(generated):
    from dmpc_codegen.bench.bandwidth import (bytes_per_iteration, working_set_bytes,
                                              workspace_sizes)

    out, _, _ = generated
    for name in PROBLEM_NAMES:
        qp = build_problem(name, CONFIG, N)
        sizes = workspace_sizes(out / f"{name}_N{N}")
        assert (sizes.n, sizes.m, sizes.nnz_a, sizes.nnz_p) == (qp.n, qp.m, qp.A.nnz, qp.P.nnz)
        # L holds at least the KKT matrix's strictly lower part: A's and P's off-diagonals.
        assert sizes.nnz_l >= qp.A.nnz + qp.P.nnz - np.count_nonzero(qp.P.diagonal())
        assert bytes_per_iteration(sizes, 8) > bytes_per_iteration(sizes, 4) > 2 * 8 * sizes.nnz_l
        # The working set holds every array once: L's values and rows, the 8 m-vectors ...
        assert bytes_per_iteration(sizes, 8) > working_set_bytes(sizes, 8) > \
            12 * sizes.nnz_l + 8 * 8 * sizes.m


def test_cli_generate(generated):
    out, _, _ = generated
    from dmpc_codegen.cli import main

    runner = CliRunner()
    config = str(REPO / "configs" / "paper.yaml")
    result = runner.invoke(main, ["generate", "--config", config, "--problem", "all",
                                  "--horizon", str(N), "--inner-horizon", str(N),
                                  "--out", str(out), "--jobs", "2"])
    assert result.exit_code == 0, result.output
    assert result.output.count("skipped") >= len(PROBLEM_NAMES)
    assert f"inner_b_N{N}" in result.output
    cascade = runner.invoke(main, ["generate", "--config", config, "--algorithm", "distributed",
                                   "--horizon", str(N), "--out", str(out), "--no-c-test"])
    assert cascade.exit_code == 0, cascade.output
    assert [line.split()[0] for line in cascade.output.splitlines() if "skipped" in line
            and not line.startswith("[")] == [f"distributed_uav_N{N}", f"distributed_usv_N{N}",
                                              f"vertical_N{N}"]
    bad = runner.invoke(main, ["generate", "--config", config, "--problem", "lateral",
                               "--out", str(out)])
    assert bad.exit_code == 2
    assert "Error: --problem: unknown problem name 'lateral'; valid problem names are: all, centralized" \
        in bad.output
    short = runner.invoke(main, ["generate", "--config", config, "--problem", "vertical",
                                 "--horizon", "1", "--out", str(out)])
    assert short.exit_code == 2 and "horizon: must be an integer of at least 2" in short.output


# ── damaged builds, Ctrl-C, unreadable manifests ────────────────────────────────────────

def copy_solvers(generated, tmp_path, names) -> Path:
    """An owned output folder holding copies of the fixture's built solver folders."""
    out, _, _ = generated
    copy = tmp_path / "out"
    claim_output_dir(copy)
    for name in names:
        shutil.copytree(out / f"{name}_N{N}", copy / f"{name}_N{N}")
    return copy


def extension_of(folder: Path) -> Path:
    manifest = json.loads((folder / "manifest.json").read_text())
    return extension_path(folder, manifest["python_module"])


LOAD_SCRIPT = """
import sys
from dmpc_codegen.backends.compiled import CompiledSolver
from dmpc_codegen.config import load_config
from dmpc_codegen.problems import build_problem
config = load_config(sys.argv[1])
try:
    CompiledSolver(build_problem(sys.argv[2], config, int(sys.argv[3])), config.solver,
                   generated_dir=sys.argv[4])
except Exception as exc:
    print(type(exc).__name__, exc)
else:
    print("loaded")
"""


def load_in_subprocess(name: str, out: Path) -> subprocess.CompletedProcess:
    """Load a compiled solver in a fresh process (a damaged extension may kill it)."""
    return subprocess.run([sys.executable, "-c", LOAD_SCRIPT, str(REPO / "configs" / "paper.yaml"),
                           name, str(N), str(out)], capture_output=True, text=True, timeout=120)


def test_truncated_extension_is_refused_then_rebuilt(generated, tmp_path):
    out = copy_solvers(generated, tmp_path, ["inner_v"])
    folder = out / f"inner_v_N{N}"
    extension = extension_of(folder)
    intact = extension.read_bytes()
    extension.write_bytes(intact[: len(intact) // 3])  # an interrupted copy
    run = load_in_subprocess("inner_v", out)
    assert run.returncode == 0, (run.returncode, run.stderr[-500:])  # no SIGBUS
    assert run.stdout.startswith("ArtifactError "), run.stdout
    assert str(folder) in run.stdout and "truncated" in run.stdout
    assert f"dmpc-codegen generate --force --config <the run's config> --problem inner_v " \
           f"--inner-horizon {N} --out {out}" in run.stdout
    # generate does not skip it as up to date; it rebuilds it from clean (CMake alone would
    # keep the truncated file, which is newer than its sources).
    (folder / BUILD_DIR / "stale-marker").write_text("")
    lines: list[str] = []
    again = generate_solvers(CONFIG, [("inner_v", N)], out, c_test=False, jobs=2,
                             report=lines.append)
    assert not again[0].skipped and again[0].build_s > 0
    assert not (folder / BUILD_DIR / "stale-marker").exists()
    assert extension.read_bytes() == intact
    assert load_in_subprocess("inner_v", out).stdout.strip() == "loaded"


def test_other_solvers_extension_is_refused(generated, tmp_path):
    out = copy_solvers(generated, tmp_path, ["inner_v", "inner_b"])
    target = extension_of(out / f"inner_v_N{N}")
    target.write_bytes(extension_of(out / f"inner_b_N{N}").read_bytes())
    qp = build_problem("inner_v", CONFIG, N)
    with pytest.raises(ArtifactError, match=rf"{out / f'inner_v_N{N}'}: damaged build, not "
                                            r"loaded: build/inner_v_n8_ext.* generate --force"):
        CompiledSolver(qp, CONFIG.solver, generated_dir=out)
    assert not is_up_to_date(out / f"inner_v_N{N}",
                             wanted_manifest(qp, CONFIG.solver, config_hash_=config_hash(CONFIG)))
    # Same size, other bytes (e.g. rebuilt by hand from edited sources): the SHA-256 tells.
    data = bytearray(extension_of(out / f"inner_b_N{N}").read_bytes())
    original = extension_of(out / f"inner_b_N{N}")
    data[len(data) // 2] ^= 0xFF
    original.write_bytes(bytes(data))
    with pytest.raises(ArtifactError, match="other contents than the manifest records"):
        CompiledSolver(build_problem("inner_b", CONFIG, N), CONFIG.solver, generated_dir=out)


def test_simulate_with_damaged_solver_is_a_one_line_error(generated, tmp_path):
    out = copy_solvers(generated, tmp_path, ["distributed_uav", "distributed_usv", "vertical"])
    extension = extension_of(out / f"vertical_N{N}")
    extension.write_bytes(extension.read_bytes()[:4096])
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(f"extends: {REPO / 'configs' / 'paper.yaml'}\nalgorithm: distributed\n"
                        f"horizon: {N}\nduration_s: 0.5\n")
    run = subprocess.run([sys.executable, "-m", "dmpc_codegen.cli", "simulate", str(scenario),
                          "--backend", "compiled", "--solvers", str(out), "--out",
                          str(tmp_path / "run"), "--no-plots"], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 2, (run.returncode, run.stderr[-800:])
    assert "Traceback" not in run.stderr
    assert f"Error: {out / f'vertical_N{N}'}: damaged build" in run.stderr
    assert "generate --force" in run.stderr


def test_force_rebuilds_from_clean(generated, tmp_path):
    out = copy_solvers(generated, tmp_path, ["inner_h"])
    folder = out / f"inner_h_N{N}"
    before = json.loads((folder / "manifest.json").read_text())["artifacts"]
    (folder / BUILD_DIR / "stale-marker").write_text("")
    forced = generate_solvers(CONFIG, [("inner_h", N)], out, force=True, c_test=False, jobs=2)
    assert not forced[0].skipped
    assert not (folder / BUILD_DIR / "stale-marker").exists()
    # A clean rebuild of the same sources gives the same files (and the same manifest).
    assert json.loads((folder / "manifest.json").read_text())["artifacts"] == before


def test_unreadable_manifest_suggests_force(generated, tmp_path):
    out = copy_solvers(generated, tmp_path, ["inner_b"])
    manifest = out / f"inner_b_N{N}" / "manifest.json"
    qp = build_problem("inner_b", CONFIG, N)
    for damaged in ("[]", manifest.read_text()[:200]):
        manifest.write_text(damaged)
        with pytest.raises(ManifestMismatchError, match=r"unreadable manifest .* generate --force "
                                                        rf".* --problem inner_b --inner-horizon {N}"):
            CompiledSolver(qp, CONFIG.solver, generated_dir=out)
        with pytest.raises(ManifestMismatchError, match="generate --force"):
            generate_solvers(CONFIG, [("inner_b", N)], out, c_test=False)
    repaired = generate_solvers(CONFIG, [("inner_b", N)], out, force=True, c_test=False,
                                jobs=2)
    assert not repaired[0].skipped
    assert CompiledSolver(qp, CONFIG.solver, generated_dir=out).solve(qp.nominal_theta()).ok


def _processes_mentioning(text: str) -> list[str]:
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            args = cmdline.read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if text in args:
            found.append(args)
    return found


def test_ctrl_c_stops_queued_builds(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "dmpc_codegen.cli", "generate", "--config",
         str(REPO / "configs" / "paper.yaml"), "--problem", "inner_v,inner_b,inner_h",
         "--inner-horizon", "9", "--out", str(out), "--jobs", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    for line in proc.stderr:
        if "compiling..." in line:
            break
    time.sleep(0.5)  # the first build is running, the others are queued
    start = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    # Seconds, not the minutes three builds take (generous: CI machines are slow and loaded).
    assert time.perf_counter() - start < 20
    assert "interrupted" in stderr and "Traceback" not in stderr
    # No queued build ran and none completed: no folder has a manifest, no build is left.
    assert not list(out.glob("*/manifest.json"))
    assert not list(out.glob("*/build/*.so"))
    deadline = time.monotonic() + 10  # the terminated compilers take a moment to exit
    while _processes_mentioning(str(out)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _processes_mentioning(str(out)) == []


# ── the C side's contracts ──────────────────────────────────────────────────────────────

def test_status_codes_come_from_osqp(generated):
    import osqp

    out, _, _ = generated
    header = (out / f"vertical_N{N}" / f"vertical_n{N}_solver.h").read_text()
    defines = dict(line.split()[1:3] for line in header.splitlines()
                   if line.startswith(f"#define VERTICAL_N{N}_") and len(line.split()) == 3)
    for name, member in osqp.SolverStatus.__members__.items():
        assert defines[f"VERTICAL_N{N}_{name.removeprefix('OSQP_')}"] == str(int(member.value))
    source = (out / f"vertical_N{N}" / f"vertical_n{N}_solver.c").read_text()
    assert f"_Static_assert(VERTICAL_N{N}_SOLVED == OSQP_SOLVED," in source


@pytest.mark.parametrize("edit, message", [
    (("#define INNER_V_N8_SOLVED 1", "#define INNER_V_N8_SOLVED 2"),
     "INNER_V_N8_SOLVED is not OSQP's OSQP_SOLVED"),
    (("typedef double inner_v_n8_real;", "typedef float inner_v_n8_real;"),
     "inner_v_n8_real is not OSQPFloat"),
])
def test_static_asserts_catch_a_header_that_disagrees_with_osqp(generated, tmp_path, edit,
                                                                 message):
    out, _, _ = generated
    folder = tmp_path / f"inner_v_N{N}"
    shutil.copytree(out / f"inner_v_N{N}", folder, ignore=shutil.ignore_patterns(BUILD_DIR))
    header = folder / f"inner_v_n{N}_solver.h"
    assert edit[0] in header.read_text()
    header.write_text(header.read_text().replace(*edit))
    with pytest.raises(CodegenError, match="CMake build failed") as info:
        compile_solver(folder)
    assert message in info.value.output


def test_extension_checks_the_buffer_format(generated):
    out, _, _ = generated
    qp = build_problem("inner_h", CONFIG, N)
    ext = CompiledSolver(qp, CONFIG.solver, generated_dir=out)._workspace.module
    z = np.zeros(qp.n)
    for wrong in (np.zeros(qp.theta_layout.size, np.int64),
                  np.zeros(qp.theta_layout.size, np.float32),
                  np.zeros(qp.theta_layout.size + 1)):
        with pytest.raises(ValueError, match=r"theta must be a contiguous array of \d+ float64 "
                                             r"values \(format 'd'\), got \d+ bytes of format"):
            ext.solve(wrong, z)
    flag, status, *_ = ext.solve(qp.nominal_theta().astype(np.float64), z)
    assert flag == 0 and status == 1


def test_c_test_program_prints_the_full_solution(generated):
    out, _, _ = generated
    qp = build_problem("distributed_uav", CONFIG, N)
    folder = out / f"distributed_uav_N{N}"
    run = subprocess.run([str(folder / BUILD_DIR / f"distributed_uav_n{N}_test")],
                         capture_output=True, text=True, check=True)
    lines = run.stdout.splitlines()
    z = np.array([float(line.split()[2]) for line in lines[1:]])
    assert [int(line.split()[1]) for line in lines[1:]] == list(range(qp.n))
    reference = make_solver("python", qp, CONFIG.solver).solve(qp.nominal_theta())
    tol = 10 * max(CONFIG.solver.eps_abs, CONFIG.solver.eps_rel)
    assert np.abs(z - reference.z).max() <= tol * (1 + np.abs(reference.z).max())


def test_cli_bench_codegen_compares_backends(generated):
    out, _, _ = generated
    from dmpc_codegen.cli import main

    result = CliRunner().invoke(main, ["bench", "codegen", "--config",
                                       str(REPO / "configs" / "paper.yaml"), "--problems",
                                       "inner_v,vertical", "--horizons", str(N), "--solves", "8",
                                       "--solver-dir", str(out)])
    assert result.exit_code == 0, result.output
    rows = [line.split("|")[1:-1] for line in result.output.splitlines()
            if line.startswith(("| inner_v ", "| vertical "))]
    assert [(r[0].strip(), int(r[1])) for r in rows] == [("inner_v", N), ("vertical", N)]
    tol = 10 * max(CONFIG.solver.eps_abs, CONFIG.solver.eps_rel)
    for row in rows:
        python_ms, compiled_ms, ratio = (float(v) for v in row[2:5])
        assert python_ms > 0 and compiled_ms > 0
        assert ratio == pytest.approx(compiled_ms / python_ms, rel=0.05, abs=0.01)  # rounded
        assert float(row[6]) <= tol
    bad = CliRunner().invoke(main, ["bench", "codegen", "--problems", ",", "--solver-dir",
                                    str(out)])
    assert bad.exit_code == 2 and "--problems: no problem names" in bad.output
