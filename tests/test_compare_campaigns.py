"""scripts/compare_campaigns.py: two campaigns on the same draws, their touchdowns paired."""

from __future__ import annotations

import importlib.util

from .helpers.campaign import ROOT
from .test_deck_campaign_table import flown

SCRIPT = ROOT / "scripts" / "compare_campaigns.py"


def script():
    spec = importlib.util.spec_from_file_location("compare_campaigns", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_touchdown_rows_pair_the_draws_both_flew_and_count_no_landing_as_99_s(tmp_path):
    a = flown(tmp_path, "a", 11, "", 2)
    b = flown(tmp_path, "b", 11, "", 2, "--limit", "1")  # cut short: one draw in common
    rows = script().touchdowns(a, b)[2:]
    cells = [[c.strip() for c in row.strip("|").split("|")] for row in rows]
    assert [(c[0], c[1], c[2]) for c in cells] == [("distributed", "A", "1"),
                                                   ("distributed", "B", "1"),
                                                   ("both", "A", "1"), ("both", "B", "1")]
    # 0.3 s runs: no touchdown, so no closing speed or tilt, and the time counted as 99 s
    assert all(c[3] == "0/1" and c[4] == c[5] == "–" and c[6] == "99.0 / 99.0" for c in cells)


def test_the_touchdown_cells_count_only_the_runs_that_touched_down():
    """Closing and tilt over the touchdowns only (a run blown off without one has neither),
    the time over all runs with no landing as 99 s; percentiles the next value up."""
    rows = [{"touched_down": True, "landed": True, "touchdown_relative_speed_mps": 0.10,
             "touchdown_pad_tilt_deg": 2.0, "landing_time_s": 10.0, "go_arounds": 1},
            {"touched_down": True, "landed": True, "touchdown_relative_speed_mps": 0.30,
             "touchdown_pad_tilt_deg": 6.0, "landing_time_s": 20.0, "go_arounds": 0},
            {"touched_down": False, "landed": False, "touchdown_relative_speed_mps": None,
             "touchdown_pad_tilt_deg": None, "landing_time_s": None, "go_arounds": 2}]
    cells = [c.strip() for c in script()._touchdowns(rows).strip("| ").split("|")]
    assert cells == ["2/3", "0.30 / 0.30 / 0.30", "6.0 / 6.0", "20.0 / 99.0", "3"]
