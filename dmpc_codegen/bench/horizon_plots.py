"""Figures of ``bench horizon``: iteration time vs N (log-log) and the Fig. 5 analogue."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt

COLORS = {"centralized": "tab:blue", "distributed": "tab:orange", "cascade_inner": "tab:green",
          "cascade_outer": "tab:red"}
STYLES = {"sparse": "-", "sparse+shift": "-.", "condensed": "--"}


def plot_scaling(data: dict, path: Path) -> None:
    """Mean iteration time (markers: median) vs N, per target and formulation, log-log."""
    fig, (ax_step, ax_outer) = plt.subplots(1, 2, figsize=(12, 4.8))
    for r in data["results"]:
        outer = r["quantity"] == "outer"
        points = sorted((e["N"], (e["outer_ms"] if outer else e["uav_ms"]) or {})
                        for e in r["evaluations"])
        points = [(n, s["mean"], s["median"]) for n, s in points if s.get("mean")]
        if not points:
            continue
        n, mean, median = zip(*points)
        ax = ax_outer if outer else ax_step
        color = COLORS.get(r["key"], "k")
        ax.plot(n, mean, STYLES.get(r["formulation"], ":"), color=color, marker="o", ms=3,
                label=f"{r['label']}, {r['formulation']}")
        ax.plot(n, median, "x", color=color, ms=4)
    ax_step.axhline(data["deadline_ms"], color="k", lw=1, ls=":",
                    label=f"T_s = {data['deadline_ms']:.0f} ms")
    ax_outer.axhline(data["outer_budget_ms"], color="k", lw=1, ls=":",
                     label=f"c·T_s = {data['outer_budget_ms']:.0f} ms")
    ax_step.set_title("UAV iteration time (per step)")
    ax_outer.set_title("cascade: UAV outer compute time (3)+(2)")
    for ax in (ax_step, ax_outer):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("horizon N (cascade inner: N_in)" if ax is ax_step else "outer horizon N")
        ax.set_ylabel("time (ms): line mean, × median")
        ax.grid(True, which="both", alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=7)
    fig.suptitle(f"Horizon scaling at {data['rate_hz']:g} Hz, backend {data['backend']}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_fig5(data: dict, path: Path) -> None:
    """Histograms of the UAV iteration times at one N, centralized vs distributed."""
    fig5 = data.get("fig5") or {}
    panels = list(fig5)
    fig, axes = plt.subplots(1, max(1, len(panels)), figsize=(5.5 * max(1, len(panels)), 4),
                             squeeze=False)
    for ax, formulation in zip(axes[0], panels):
        horizon = None
        top = max((max(e["uav_samples_ms"], default=0) for e in fig5[formulation].values()),
                  default=0)
        bins = np.linspace(0, max(top, 1e-3) * 1.05, 30)  # shared: the two are comparable
        for algorithm, e in fig5[formulation].items():
            horizon = e["N"]
            ax.hist(e["uav_samples_ms"], bins=bins, alpha=0.6, color=COLORS.get(algorithm),
                    label=f"{algorithm} (median {e['uav_ms']['median']:.1f} ms)")
        ax.axvline(data["deadline_ms"], color="k", ls=":", lw=1, label="T_s")
        ax.set_title(f"{formulation}, N = {horizon}")
        ax.set_xlabel("UAV iteration time (ms)")
        ax.set_ylabel("iterations")
        ax.legend(fontsize=8)
    fig.suptitle("Fig. 5 analogue: iteration-time distribution, Algorithms 1 and 2")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
