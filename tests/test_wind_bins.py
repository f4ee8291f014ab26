"""scripts/wind_bins.py: several campaign folders are paired only when they hold the same draws."""

from __future__ import annotations

import importlib.util
from types import SimpleNamespace

import pytest

from .helpers.campaign import ROOT


def script():
    spec = importlib.util.spec_from_file_location("wind_bins", ROOT / "scripts" / "wind_bins.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run(draw: int, speed: float, **extra):
    return SimpleNamespace(draw=draw, drawn={"world.wind.mean_mps.speed": speed, **extra})


def test_folders_of_other_draws_are_refused_naming_the_draw():
    a = [run(0, 9.5), run(1, 10.2)]
    with pytest.raises(SystemExit, match="draw 1 differs between a and b"):
        script().same_draws({"a": a, "b": [run(0, 9.5), run(1, 3.0)]})


def test_folders_of_the_same_draws_pair_whatever_else_one_of_them_drew():
    a = [run(0, 9.5), run(1, 10.2)]
    script().same_draws({"a": a, "b": [run(1, 10.2, **{"uav.max_acceleration": 6.0})]})
