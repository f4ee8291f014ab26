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


def flown(tmp_path, name: str, seed: int, compare: str = "", runs: int = 2, *extra: str,
          out: str = "out", base: str = TINY_BASE):
    folder = tmp_path / name
    folder.mkdir()
    (folder / "base.yaml").write_text(base)
    spec = folder / "spec.yaml"
    spec.write_text(f"base: base.yaml\nalgorithms: [distributed]\nruns: {runs}\nseed: {seed}\n"
                    f"{compare}vary:{VARY}\n")
    result = campaign_run(spec, folder / out, *extra)
    assert result.exit_code == 0, result.output
    return folder / out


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


def test_an_uncompared_other_campaign_is_paired_whole_and_labelled_by_its_folder(tmp_path):
    """Two arms of the same draws set apart in their base scenarios (no compared key)."""
    base = flown(tmp_path, "base", 11, "", 2, out="arm-a")
    other = flown(tmp_path, "other", 11, "", 2, out="arm-b",
                  base=TINY_BASE + "\nlanding: {decision_height_m: 0.6}\n")
    rows = script().table(other, None, (base, None))
    assert "`campaign`" in rows[0]
    cells = [[c.strip() for c in row.strip("|").split("|")] for row in rows[2:]]
    assert [(c[2], c[3]) for c in cells] == [("arm-a", "2"), ("arm-b", "2")] * 2
    assert all(", p = " in c[-1] for c in cells[1::2])  # McNemar per sea state
    with pytest.raises(SystemExit, match=r"compares no key; give it without :fixed"):
        script().table(other, None, (base, "fixed"))
