"""The PNG of a deployed run: the message latency and plan age of each agent over time
(matplotlib, headless; the run's other plots, the 3-D view among them, are sim's)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..sim.plots import column, save_png

DEPLOYMENT = "deployment_latency.png"


def deployment(lat, age, logs: dict[str, list[dict]], sample_time: float) -> None:
    """Latency of the messages each agent received, and the age of its peer's plan (steps
    since the newest peer step heard), per step of each agent's log."""
    for role, color in (("uav", "tab:blue"), ("usv", "tab:green")):
        rows = [r for r in logs.get(role, []) if "plan_age" in r]
        t = np.array([r["step"] * sample_time for r in rows])
        lat.plot(t, column(rows, "latency_ms"), ".", markersize=3, color=color,
                 label=f"{role.upper()} received")
        age.step(t, column(rows, "plan_age"), where="post", color=color,
                 label=f"{role.upper()}'s copy of the other's plan")
    lat.set_ylabel("message latency (ms)")
    age.set_ylabel("plan age (steps)")
    age.set_xlabel("time (s)")
    for ax in (lat, age):
        ax.legend(fontsize=8)


def plot_deployment(run_dir: str | Path, logs: dict[str, list[dict]], sample_time: float) -> Path:
    fig, (lat, age) = plt.subplots(2, 1, figsize=(7, 5), dpi=110, sharex=True)
    deployment(lat, age, logs, sample_time)
    return save_png(fig, Path(run_dir) / DEPLOYMENT)
