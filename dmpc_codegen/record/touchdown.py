"""Summary fields of the world: the touchdown on the moving pad and the agents' view error."""

from __future__ import annotations

from ..world.touchdown import Touchdown, classify
from .stats import sample_stats


def touchdown_of(final: dict) -> Touchdown:
    """The touchdown in a run's final row (closing speed −ḣ = ż_pad − w)."""
    return Touchdown(distance_m=float(final["d"]), relative_speed_mps=float(-final["uav_w"]),
                     pad_tilt_deg=float(final.get("pad_tilt", 0.0)),
                     heave_m=float(final.get("pad_z", 0.0)))


def world_summary(config, rows: list[dict], touched: bool) -> dict:
    """touchdown_* fields, the outcome, the estimation error and the world's settings."""
    fields: dict = {"touchdown_relative_speed_mps": None, "touchdown_pad_tilt_deg": None,
                    "touchdown_heave_m": None, "touchdown_outcome": None}
    if touched:
        touchdown = touchdown_of(rows[-1])
        fields.update(touchdown_relative_speed_mps=touchdown.relative_speed_mps,
                      touchdown_pad_tilt_deg=touchdown.pad_tilt_deg,
                      touchdown_heave_m=touchdown.heave_m,
                      touchdown_outcome=classify(touchdown, config.safety.d_l,
                                                 config.world.touchdown))
    fields["estimation_error_m"] = {
        role: sample_stats([r[f"{role}_est_err"] for r in rows[:-1] if f"{role}_est_err" in r],
                           ("mean", "p95", "max"))
        for role in ("uav", "usv")}
    fields["world"] = config.world.model_dump(mode="json")
    return fields

