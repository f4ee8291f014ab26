"""scripts/deck_campaign_table.py --paired: an uncompared campaign against another's arm."""

from __future__ import annotations

import importlib.util

import pytest

from .helpers.campaign import ROOT, TINY_BASE, campaign_run

SPEC = ROOT / "scripts" / "deck_campaign_table.py"
VARY = """
  world.sea:
    grid:
      - {significant_wave_height_m: 0.3, peak_period_s: 2.3}
      - {significant_wave_height_m: 0.0, peak_period_s: 4.0}
  initial.usv.position: {uniform: [[-3.0, -3.0], [3.0, 3.0]]}"""


def script():
    spec = importlib.util.spec_from_file_location("deck_campaign_table", SPEC)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def flown(tmp_path, name: str, seed: int, compare: str = "", runs: int = 2, *extra: str):
    folder = tmp_path / name
    folder.mkdir()
    (folder / "base.yaml").write_text(TINY_BASE)
    spec = folder / "spec.yaml"
    spec.write_text(f"base: base.yaml\nalgorithms: [distributed]\nruns: {runs}\nseed: {seed}\n"
                    f"{compare}vary:{VARY}\n")
    result = campaign_run(spec, folder / "out", *extra)
    assert result.exit_code == 0, result.output
    return folder / "out"


def test_paired_rows_compare_the_other_campaigns_arm_on_the_draws_flown(tmp_path):
    paper = flown(tmp_path, "paper", 11, "compare:\n  landing.deck: [fixed, predicted]\n")
    at_sea = flown(tmp_path, "at-sea", 11, "", 2, "--limit", "2")  # cut short: paper's draws 0, 1
    rows = script().table(at_sea, None, (paper, "fixed"))[2:]
    cells = [[c.strip() for c in row.strip("|").split("|")] for row in rows]
    assert [(c[0], c[2], c[3]) for c in cells] == [("0.3", "fixed", "2"), ("0.3", "out", "2")]
    assert cells[0][-1] == "" and ", p = " in cells[1][-1]  # McNemar on the two pairs


def test_paired_folders_with_other_draws_are_refused(tmp_path):
    paper = flown(tmp_path, "paper", 11, "compare:\n  landing.deck: [fixed, predicted]\n")
    other = flown(tmp_path, "other", 12, "", 2, "--limit", "1")
    with pytest.raises(SystemExit, match="draw 0 differs"):
        script().table(other, None, (paper, "fixed"))
    with pytest.raises(SystemExit, match=r"no run of .* = 'fixd' .*its values: fixed, predicted"):
        script().table(other, None, (paper, "fixd"))  # a misspelt arm: not SEA's alone


def test_two_uncompared_campaigns_on_the_same_draws_pair_by_folder(tmp_path):
    """A lever flown on the at-sea campaign's draws against the at-sea campaign itself:
    neither has a compared key, so each is labelled by its folder; a VALUE is refused."""
    at_sea = flown(tmp_path, "at-sea", 11, "", 2, "--limit", "2")
    lever = flown(tmp_path, "lever", 11, "", 2, "--limit", "2")
    rows = script().table(lever, None, (at_sea, None))
    assert "`campaign`" in rows[0]
    cells = [[c.strip() for c in row.strip("|").split("|")] for row in rows[2:]]
    assert [(c[0], c[2], c[3]) for c in cells] == [("0.3", str(at_sea), "2"), ("0.3", "out", "2")]
    assert ", p = " in cells[1][-1]
    with pytest.raises(SystemExit, match="has no compared key: give it without :fixed"):
        script().table(lever, None, (at_sea, "fixed"))
