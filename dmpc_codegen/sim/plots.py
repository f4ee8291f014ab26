"""Plots of a landing, after the paper's Figs. 6–7, plus a top view, altitude over time and a
3-D view of both trajectories and the pad."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..config import Config
from ..record import frames
from ..record.summary import RunSummary
from ..safety import min_height

PLOTS = ("altitude_vs_distance.png", "top_view.png", "altitude_time.png")
VIEW_3D = "view_3d.png"


def column(rows: list[dict], key: str) -> np.ndarray:
    """A row column as floats, NaN where a row lacks it."""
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
    usv = np.column_stack([column(rows, "usv_x"), column(rows, "usv_y"), deck])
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


def save_png(fig, path: Path) -> Path:
    """Save atomically (a partial file renamed into place) and close the figure."""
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
    return save_png(fig, Path(run_dir) / VIEW_3D)


def _series(rows: list[dict], key: str) -> np.ndarray:
    return np.array([float(r[key]) for r in rows])


def _title(summary: RunSummary) -> str:
    landed = "landed" if summary.landed else "did not land"
    return (f"{summary.algorithm} (N={summary.horizon}, {summary.backend}): {landed}, "
            f"{summary.safety_violation_steps} violation steps")


def _dropout_mask(rows: list[dict]) -> np.ndarray:
    return _series(rows, "link_down").astype(bool) if "link_down" in rows[0] else np.zeros(len(rows), bool)


def altitude_vs_distance(ax, config: Config, rows: list[dict]) -> None:
    d, h = _series(rows, "d"), _series(rows, "uav_h")
    grid = np.linspace(0, max(d.max(), config.safety.d_s) * 1.1, 400)
    boundary = min_height(grid, config.safety)
    ax.fill_between(grid, 0, boundary, hatch="//", facecolor="none", edgecolor="tab:red",
                    linewidth=0, label="danger region")
    ax.plot(grid, boundary, color="tab:red", linewidth=1)
    down = _dropout_mask(rows)
    ax.plot(np.where(down, np.nan, d), np.where(down, np.nan, h), color="tab:blue",
            label="UAV, link up")
    if down.any():
        edges = down | np.roll(down, -1) | np.roll(down, 1)
        ax.plot(np.where(edges, d, np.nan), np.where(edges, h, np.nan), "-.",
                color="tab:orange", label="UAV, communication break")
    ax.set_xlabel("horizontal distance d_hor (m)")
    ax.set_ylabel("altitude h_UAV (m)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.legend(loc="lower right")


def top_view(ax, rows: list[dict]) -> None:
    for prefix, label, color in (("uav", "UAV", "tab:blue"), ("usv", "USV", "tab:green")):
        x, y = _series(rows, f"{prefix}_x"), _series(rows, f"{prefix}_y")
        ax.plot(x, y, color=color, label=label)
        ax.plot(x[0], y[0], "o", color=color)
        ax.plot(x[-1], y[-1], "x", color=color, markersize=9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(title="o start, x end")


def altitude_time(ax, config: Config, rows: list[dict]) -> None:
    t = _series(rows, "t")
    ax.plot(t, _series(rows, "uav_h"), label="h_UAV")
    ax.plot(t, _series(rows, "h_min"), "--", color="tab:red", label="safety bound h_min(d)")
    ax.plot(t, _series(rows, "d"), ":", color="tab:green", label="distance d")
    if _deck_moves(rows):  # the UAV's altitude over the pad's height, above the water line
        ax.plot(t, _series(rows, "uav_z"), color="tab:purple", linewidth=1, label="altitude z_UAV")
        ax.plot(t, _series(rows, "pad_z"), color="tab:brown", label="pad height z_pad")
        ax.axhline(0.0, color="tab:gray", linewidth=0.5)
    for dropout in config.comms.dropouts:
        ax.axvspan(dropout.start_s, dropout.start_s + dropout.duration_s, color="tab:orange",
                   alpha=0.2, label="communication break")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("m")
    if not _deck_moves(rows):
        ax.set_ylim(bottom=0)
    ax.legend()


def _deck_moves(rows: list[dict]) -> bool:
    return "pad_z" in rows[0] and any(r.get("pad_z") for r in rows)


def plot_run(run_dir: str | Path, config: Config, rows: list[dict],
             summary: RunSummary) -> list[Path]:
    """Write the three PNGs and the 3-D view into ``run_dir`` (each atomically); returns their
    paths."""
    run_dir = Path(run_dir)
    paths = []
    for name, draw in zip(PLOTS, (lambda ax: altitude_vs_distance(ax, config, rows),
                                  lambda ax: top_view(ax, rows),
                                  lambda ax: altitude_time(ax, config, rows))):
        fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
        draw(ax)
        ax.set_title(_title(summary), fontsize=9)
        paths.append(save_png(fig, run_dir / name))
    paths.append(plot_view_3d(run_dir, config, rows, summary))
    return paths
