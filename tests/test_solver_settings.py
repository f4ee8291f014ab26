"""Per-problem solver choice and settings (``solver.problems.<name>``) reach the solvers."""

import numpy as np
import pytest

from dmpc_codegen.backends import SolveStatus, solver_factory
from dmpc_codegen.config import SolverParams, config_hash, config_from_dict
from dmpc_codegen.errors import ConfigError
from dmpc_codegen.problems import build_problem

from .helpers.problems import CONFIG, N, random_theta
from .helpers.reference import solve_reference


def _config(problems: dict, solver: dict | None = None):
    return CONFIG.with_overrides({"solver": {**(solver or {}), "problems": problems}})


def _theta(name: str, seed: int = 3):
    qp = build_problem(name, CONFIG, N)
    values = random_theta(name, np.random.default_rng(seed))
    return values, qp.pack_theta(**values)


def test_a_problem_entry_changes_that_problem_only():
    config = _config({"vertical": {"max_iter": 7}})
    make = solver_factory("python", config)
    _, theta_v = _theta("vertical")
    _, theta_h = _theta("distributed_uav")
    capped = make("vertical", N).solve(theta_v)
    assert (capped.status, capped.iterations) == (SolveStatus.MAX_ITER, 7)
    assert make("distributed_uav", N).solve(theta_h).status is SolveStatus.SOLVED
    assert solver_factory("python", CONFIG)("vertical", N).solve(theta_v).ok


def test_per_problem_tolerances_reach_the_solver():
    """eps 0.1 for (2) alone: fewer iterations and a solution farther from an independent
    solve than with the default 1e-3."""
    values, theta = _theta("vertical")
    reference = solve_reference("vertical", CONFIG, N, values)["x"]
    loose = _config({"vertical": {"eps_abs": 0.1, "eps_rel": 0.1}})
    runs = {}
    for label, config in (("default", CONFIG), ("loose", loose)):
        result = solver_factory("python", config)("vertical", N).solve(theta)
        error = np.max(np.abs(build_problem("vertical", CONFIG, N).unpack(result.z)["x"]
                              - reference))
        runs[label] = (result.iterations, error)
    assert runs["loose"][0] < runs["default"][0] and runs["loose"][1] > 10 * runs["default"][1]


def test_each_osqp_setting_reaches_osqp():
    keys = {"rho": 0.7, "sigma": 1e-4, "alpha": 1.1, "adaptive_rho_interval": 15,
            "check_termination": 3, "scaling": 2, "adaptive_rho": False}
    solver = solver_factory("python", _config({"vertical": keys}))("vertical", N)
    native = solver._osqp.settings
    for key, value in keys.items():
        assert getattr(native, key) == pytest.approx(float(value)), key
    # check_termination 3: a solve that converges stops on a multiple of 3.
    assert solver.solve(_theta("vertical")[1]).iterations % 3 == 0


def test_a_problem_backend_overrides_the_command_backend():
    make = solver_factory("python", _config({"vertical": {"backend": "piqp"}}))
    assert (make("vertical", N).backend, make("distributed_uav", N).backend) == ("piqp", "python")


def test_defaults_leave_settings_and_config_hash_as_they_were():
    assert CONFIG.solver.for_problem("vertical").osqp_settings() == SolverParams().osqp_settings()
    assert "problems" not in SolverParams().osqp_settings()
    assert "sigma" not in SolverParams().osqp_settings()
    # An empty entry changes nothing the solvers see; a set key does.
    assert config_hash(_config({})) == config_hash(CONFIG)
    assert config_hash(_config({"vertical": {"rho": 1.0}})) != config_hash(CONFIG)


@pytest.mark.parametrize("problems,message", [
    ({"vertical": {"rho": 0}}, "solver.problems.vertical.rho: must be positive, got 0.0"),
    ({"vertcal": {"rho": 1.0}}, "solver.problems.vertcal: unknown key"),
    ({"vertical": {"alpha": 2.0}}, "solver.problems.vertical.alpha: must be in (0, 2), got 2.0"),
    ({"vertical": {"backend": "fortran"}},
     "solver.problems.vertical.backend: must be one of python, compiled, piqp, got 'fortran'"),
])
def test_bad_problem_settings_are_one_line_errors_naming_the_key(problems, message):
    with pytest.raises(ConfigError) as info:
        config_from_dict({"solver": {"problems": problems}})
    assert str(info.value).startswith(message) and "\n" not in str(info.value)


@pytest.mark.slow
def test_compiled_solvers_bake_in_their_problem_settings(tmp_path):
    """The generated C has (2)'s own settings: max_iter 7 stops it at 7 iterations, alpha 1.0
    gives the interpreted solver's iterations with alpha 1.0, not the default's."""
    from dmpc_codegen.codegen import generate_solvers

    _, theta = _theta("vertical")
    for entry in ({"max_iter": 7}, {"alpha": 1.0, "check_termination": 1}):
        config = _config({"vertical": entry})
        out = tmp_path / str(len(entry))
        generate_solvers(config, [("vertical", N)], out, c_test=False, jobs=2)
        compiled = solver_factory("compiled", config, out)("vertical", N).solve(theta)
        python = solver_factory("python", config)("vertical", N).solve(theta)
        assert (compiled.status, compiled.iterations) == (python.status, python.iterations)
        assert np.allclose(compiled.z if compiled.ok else 0, python.z if python.ok else 0,
                           atol=1e-9)
    default = solver_factory("python", CONFIG)("vertical", N).solve(theta)
    assert default.iterations != python.iterations


def test_a_campaign_solver_set_key_changes_with_a_problem_setting_only():
    from dmpc_codegen.campaign.solvers import set_key

    pairs = [("vertical", N), ("distributed_uav", N)]
    assert set_key(_config({}), pairs) == set_key(CONFIG, pairs)
    assert set_key(_config({"vertical": {"rho": 1.0}}), pairs) != set_key(CONFIG, pairs)
