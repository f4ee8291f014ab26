"""``dmpc-codegen check``: --config and its positional alias, --theta layouts."""

from __future__ import annotations

from click.testing import CliRunner

from dmpc_codegen.cli import main

PAPER = "configs/paper.yaml"


def run(*args):
    return CliRunner().invoke(main, ["check", *args])


def test_theta_prints_the_layout_at_the_configured_horizon():
    result = run("--config", PAPER, "--theta", "vertical")
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    N = 100  # paper.yaml's horizon
    assert lines[0] == f"# theta of vertical (N = {N}): {2 + 2 * (N + 1)} numbers, matrices row-major"
    rows = [line.split() for line in lines[2:]]
    assert rows == [["x0", "0", "2", "2"], ["d", "2", str(N + 1), str(N + 1)],
                    ["b", str(3 + N), str(N + 1), str(N + 1)]]


def test_theta_of_a_matrix_field_and_a_given_horizon():
    result = run(PAPER, "--theta", "distributed_uav", "--horizon", "10")
    assert result.exit_code == 0, result.output
    assert result.output.splitlines()[-1].split() == ["x_other", "4", "44", "11", "x", "4"]


def test_positional_config_is_an_alias_of_the_option():
    by_option, by_alias = run("--config", PAPER, "--no-sizes"), run(PAPER, "--no-sizes")
    assert by_option.exit_code == by_alias.exit_code == 0
    assert by_option.output == by_alias.output and f"# {PAPER}: valid" in by_option.output


def test_two_different_configs_are_refused():
    result = run(PAPER, "--config", "configs/scenarios/nominal.yaml")
    assert result.exit_code == 2 and "two configs given" in result.output


def test_unknown_theta_problem_lists_the_names():
    result = run("--theta", "sideways")
    assert result.exit_code == 2 and "vertical" in result.output


def test_every_option_has_help():
    from dmpc_codegen.cli.check import check

    assert all(p.help for p in check.params if p.param_type_name == "option")
