"""The scenario files the deployed-agent tests write: a shipped scenario at small horizons
(N = 20, outer 20, inner 10), quick to build and to solve in real time on a loaded machine."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SMALL_HORIZONS = "horizon: 20\nouter_horizon: 20\ninner_horizon: 10\n"


def small_scenario_text(base: str = "nominal", duration_s: float | None = None,
                        extra: str = "") -> str:
    """``configs/scenarios/<base>.yaml`` at the small horizons, then ``extra`` YAML lines."""
    duration = "" if duration_s is None else f"duration_s: {duration_s}\n"
    return f"extends: {ROOT}/configs/scenarios/{base}.yaml\n{SMALL_HORIZONS}{duration}{extra}"


def write_small_scenario(path: Path, base: str = "nominal", duration_s: float | None = None,
                         extra: str = "") -> str:
    path.write_text(small_scenario_text(base, duration_s, extra))
    return str(path)
