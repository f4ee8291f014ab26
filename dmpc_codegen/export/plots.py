"""More PNGs of a run: a 3-D view of both trajectories and the pad, and for deployed runs the
message latency and plan age of each agent over time (matplotlib, headless)."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..config import Config
from ..safety import min_height
from . import frames

VIEW_3D = "view_3d.png"
DEPLOYMENT = "deployment_latency.png"


def _column(rows: list[dict], key: str) -> np.ndarray:
    return np.array([frames.value(r, key, np.nan) for r in rows])


def _danger_surface(ax, config: Config, centre: np.ndarray, z0: float) -> None:
    """h = h_min(d) around the pad at ``centre``, from the pad's edge out past d_s."""
    s = config.safety
    r, a = np.meshgrid(np.linspace(s.d_l, s.d_s + 2.0, 12), np.linspace(0, 2 * np.pi, 37))
    ax.plot_surface(centre[0] + r * np.cos(a), centre[1] + r * np.sin(a),
                    z0 + min_height(r, s), color="tab:red", alpha=0.15, linewidth=0)


def view_3d(ax, config: Config, rows: list[dict]) -> None:
    uav = np.array([frames.uav_pose(r).translation for r in rows])
    deck = np.array([frames.pad_height(r) for r in rows])
    usv = np.column_stack([_column(rows, "usv_x"), _column(rows, "usv_y"), deck])
    ax.plot(*uav.T, color="tab:blue", label="UAV")
    ax.plot(*usv.T, color="tab:green", label="USV (pad)")
    angle = np.linspace(0, 2 * np.pi, 60)
    for i, style in ((0, ":"), (-1, "-")):  # the pad disc at the start and at the end
        ax.plot(usv[i, 0] + config.safety.d_l * np.cos(angle),
                usv[i, 1] + config.safety.d_l * np.sin(angle),
                np.full_like(angle, usv[i, 2]), style, color="tab:green")
    _danger_surface(ax, config, usv[-1], usv[-1, 2])
    ax.scatter(*uav[0], color="tab:blue", marker="o")
    ax.scatter(*uav[-1], color="tab:blue", marker="x", s=50)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_box_aspect(np.ptp(np.vstack([uav, usv]), axis=0) + 1.0)  # metres alike on all axes
    ax.legend(title="danger region at the end (red)", fontsize=8)


def _save(fig, path: Path) -> Path:
    """Save atomically (a partial file renamed into place)."""
    fig.tight_layout()
    partial = path.with_name(f".{path.name}.partial")
    try:
        fig.savefig(partial, format="png", metadata={"Software": None})
        os.replace(partial, path)
    finally:
        plt.close(fig)
        partial.unlink(missing_ok=True)
    return path


def plot_view_3d(run_dir: str | Path, config: Config, rows: list[dict], summary) -> Path:
    fig = plt.figure(figsize=(7, 5.5), dpi=110)
    ax = fig.add_subplot(projection="3d")
    view_3d(ax, config, rows)
    landed = "landed" if summary["landed"] else "did not land"
    ax.set_title(f"{summary['algorithm']} (N={summary['horizon']}): {landed}", fontsize=9)
    return _save(fig, Path(run_dir) / VIEW_3D)


def deployment(lat, age, logs: dict[str, list[dict]], sample_time: float) -> None:
    """Latency of the messages each agent received, and the age of its peer's plan (steps
    since the newest peer step heard), per step of each agent's log."""
    for role, color in (("uav", "tab:blue"), ("usv", "tab:green")):
        rows = [r for r in logs.get(role, []) if "plan_age" in r]
        t = np.array([r["step"] * sample_time for r in rows])
        lat.plot(t, _column(rows, "latency_ms"), ".", markersize=3, color=color,
                 label=f"{role.upper()} received")
        age.step(t, _column(rows, "plan_age"), where="post", color=color,
                 label=f"{role.upper()}'s copy of the other's plan")
    lat.set_ylabel("message latency (ms)")
    age.set_ylabel("plan age (steps)")
    age.set_xlabel("time (s)")
    for ax in (lat, age):
        ax.legend(fontsize=8)


def plot_deployment(run_dir: str | Path, logs: dict[str, list[dict]], sample_time: float) -> Path:
    fig, (lat, age) = plt.subplots(2, 1, figsize=(7, 5), dpi=110, sharex=True)
    deployment(lat, age, logs, sample_time)
    return _save(fig, Path(run_dir) / DEPLOYMENT)
