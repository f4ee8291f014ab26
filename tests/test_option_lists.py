"""Comma-separated options (--horizons, --problems, --backends, --algorithms, --targets,
--start, --sea-states, --methods, --scenarios, generate --problem): one parser; a bad value
is one line naming the flag and the value, exit status 2, before anything runs."""

import click
from click.testing import CliRunner
import pytest

from dmpc_codegen.cli.common import HORIZONS, PROBLEM_LIST, CommaList
from dmpc_codegen.config import MAX_HORIZON
from dmpc_codegen.problems import PROBLEM_NAMES

from .helpers.cli import run_main

VALID_PROBLEMS = "valid problem names are: all, " + ", ".join(PROBLEM_NAMES)


@pytest.mark.parametrize("args, line", [
    (("bench", "qp", "--horizons", "20,x"), "--horizons: horizon 'x' in '20,x': not an integer"),
    (("bench", "qp", "--horizons", "1"), f"--horizons: horizon '1': outside 2…{MAX_HORIZON}"),
    (("bench", "zenoh", "--horizons", "0,20"),
     f"--horizons: horizon '0' in '0,20': outside 2…{MAX_HORIZON}"),
    (("bench", "codegen", "--horizons", " , "), "--horizons: no horizons in ' , '; give at "
                                                "least one"),
    (("bench", "bandwidth", "--horizons", "20,20"),
     "--horizons: horizon '20' given twice in '20,20'"),
    (("bench", "qp", "--problems", "vertical,vertcal"),
     f"--problems: unknown problem name 'vertcal' in 'vertical,vertcal'; {VALID_PROBLEMS}"),
    (("generate", "--problem", ","),
     f"--problem: no problem names in ','; give at least one; {VALID_PROBLEMS}"),
    (("bench", "qp", "--backends", "python,gurobi"), "--backends: unknown backend 'gurobi' in "
     "'python,gurobi'; valid backends are: python, compiled, piqp"),
    (("bench", "step", "--algorithms", "fast"), "--algorithms: unknown algorithm 'fast'; valid "
                                                "algorithms are: centralized, distributed, cascade"),
    (("bench", "horizon", "--targets", "outer"), "--targets: unknown target 'outer'; valid "
     "targets are: centralized, distributed, cascade_outer, cascade_inner"),
    (("bench", "horizon", "--start", "distributed=1"),
     "--start: target start 'distributed=1': expected KEY=N with an integer N >= 2"),
    (("bench", "horizon", "--start", "distributed=50,distributed=60"),
     "--start: target 'distributed' given twice"),
    (("bench", "deck-prediction", "--sea-states", "2,7"),
     "--sea-states: unknown sea state '7' in '2,7'; valid sea states are: 1, 2, 3, 4, 5"),
    (("bench", "deck-prediction", "--methods", "kalman"),
     "--methods: unknown method 'kalman'; valid methods are: regression, oscillators"),
    (("bench", "landings", "--scenarios", ","), "--scenarios: no scenario files in ','; give "
                                                "at least one"),
])
def test_a_bad_list_is_one_line_naming_the_flag_and_the_value_exit_2(args, line):
    result = run_main(*args)
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert result.stderr.strip().splitlines() == [f"Error: {line}"]
    assert result.stdout == ""


def _convert(kind: click.ParamType, value: str):
    return kind.convert(value, None, None)


def test_a_list_is_its_items_in_order_blanks_ignored_all_for_every_choice():
    assert _convert(HORIZONS, " 100, 2000,,") == (100, 2000)
    assert _convert(PROBLEM_LIST, "all") == tuple(PROBLEM_NAMES)
    assert _convert(PROBLEM_LIST, "inner_v,all") == ("inner_v", *(
        n for n in PROBLEM_NAMES if n != "inner_v"))
    assert _convert(CommaList("target", ("a", "b"), empty=True), "") == ()
    assert _convert(CommaList("x", ("a",)), ("a",)) == ("a",)  # a default converted already


def test_a_list_option_hands_the_command_its_parsed_items():
    seen = {}

    @click.command()
    @click.option("--horizons", type=HORIZONS, default="20,100")
    def command(horizons):
        seen["horizons"] = horizons

    assert CliRunner().invoke(command, []).exit_code == 0
    assert seen["horizons"] == (20, 100)
