"""summary.json of a run, computed from its time series (simulated or merged agent logs)."""

from __future__ import annotations

import numpy as np

from ..config import Config

SAFETY_TOLERANCE_M = 1e-6
"""Margins above −tolerance count as safe (solver tolerance, not a modelling allowance)."""


def timing_stats(ms) -> dict:
    ms = np.asarray([v for v in ms if v == v], dtype=float)
    if ms.size == 0:
        return {"mean": None, "median": None, "p95": None, "max": None}
    return {"mean": float(ms.mean()), "median": float(np.median(ms)),
            "p95": float(np.percentile(ms, 95)), "max": float(ms.max())}


def summarize(config: Config, algorithm: str, backend: str, rows: list[dict], counters: dict,
              wall_s: float | None) -> dict:
    final = rows[-1]
    touched = final["uav_h"] <= config.landing_tolerance_m
    landed = bool(touched and final["d"] < config.safety.d_l)
    margins = np.array([r["margin"] for r in rows])
    uav_ms = [r.get("uav_ms", float("nan")) for r in rows[:-1]]
    deadline_ms = config.sample_time * 1e3
    simulated_s = final["t"]
    links = [counters.get("uav_to_usv", {}), counters.get("usv_to_uav", {})]
    uav, usv = counters.get("uav", {}), counters.get("usv", {})
    return {
        "algorithm": algorithm,
        "backend": backend,
        "horizon": config.plan_horizon(algorithm),
        "inner_horizon": config.inner_horizon if algorithm == "cascade" else None,
        "outer_period": config.outer_period if algorithm == "cascade" else None,
        "landed": landed,
        "touched_down": bool(touched),
        "landing_time_s": float(simulated_s) if landed else None,
        "touchdown_distance_m": float(final["d"]) if touched else None,
        "touchdown_vertical_speed_mps": float(-final["uav_w"]) if touched else None,
        "safety_violation_steps": int((margins < -SAFETY_TOLERANCE_M).sum()),
        "min_safety_margin_m": float(margins.min()),
        "iteration_ms": timing_stats(uav_ms),
        "usv_iteration_ms": timing_stats([r.get("usv_ms", float("nan")) for r in rows[:-1]]),
        "deadline_misses": int(sum(v > deadline_ms for v in uav_ms if v == v)),
        "outer_budget_misses": int(uav.get("outer_budget_misses", 0))
        + int(usv.get("outer_budget_misses", 0)),
        "guard_steps": int(uav.get("guard_steps", 0)),
        "qp_failures": {"uav": int(uav.get("qp_failures", 0)), "usv": int(usv.get("qp_failures", 0))},
        "messages_sent": int(sum(link.get("sent", 0) for link in links)),
        "messages_lost": int(sum(link.get("lost", 0) for link in links)),
        "steps": len(rows) - 1,
        "simulated_s": float(simulated_s),
        "wall_s": wall_s,
        "realtime_factor": float(simulated_s / wall_s) if wall_s else None,
        "seed": config.seed,
    }
