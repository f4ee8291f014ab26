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
