"""The disturbance observer's errors on its own model plus a constant disturbance.

Monte Carlo runs of the UAV's horizontal model (the observer's Φ, Γ, with its assumed process
and measurement noise) pushed by a constant acceleration drawn per run; the observer starts
from the first measurement with d̂ = 0. Writes a PNG (the disturbance error of every run with
the filter's ±2σ, and the averaged NEES of ξ = [x; d] against the two-sided 95 % χ² band) and
prints a table.

    python scripts/disturbance_observer_errors.py --out observer_errors.png
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import scipy.stats

from dmpc_codegen.config import load_config
from dmpc_codegen.estimation.disturbance import (MEASUREMENT_SIGMA, MODEL_SIGMA_MPS2,
                                                 DisturbanceObserver, observer_model)
from dmpc_codegen.models import disturbance_matrix, uav_horizontal


def run(runs: int, steps: int, sigma: float, seed: int):
    model = uav_horizontal(load_config("configs/paper.yaml"))
    om = observer_model(model, sigma)
    E, t, nx = disturbance_matrix(model), model.sample_time, model.nx
    rng = np.random.default_rng(seed)
    errors = np.zeros((runs, steps, 2))
    nees = np.zeros((runs, steps))
    for i in range(runs):
        xi = np.concatenate([np.zeros(nx), rng.uniform(-2.0, 2.0, 2)])  # 0–20 m/s on k_d 0.1
        observer = DisturbanceObserver(model, sigma)
        for k in range(steps):
            observer.update(xi[:nx] + rng.normal(0, MEASUREMENT_SIGMA, nx))
            error = observer.xi - xi
            errors[i, k] = error[nx:]
            nees[i, k] = error @ np.linalg.solve(om.covariance, error)
            u = rng.uniform(-1, 1, 2)
            observer.applied(u)
            w = np.concatenate([E @ rng.normal(0, MODEL_SIGMA_MPS2 / np.sqrt(t), 2),
                                rng.normal(0, sigma * np.sqrt(t), 2)])
            xi = om.phi @ xi + om.gamma @ u + w
    return om, t, errors, nees


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="observer_errors.png")
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--sigma", type=float, default=0.2, help="estimation.disturbance_sigma_mps2")
    parser.add_argument("--seed", type=int, default=11)
    args = parser.parse_args()
    om, t, errors, nees = run(args.runs, args.steps, args.sigma, args.seed)
    n, time = om.phi.shape[0], np.arange(args.steps) * t
    low, high = scipy.stats.chi2.ppf([0.025, 0.975], n * args.runs) / args.runs
    mean_nees = nees.mean(axis=0)
    two_sigma = 2 * np.sqrt(np.diag(om.covariance)[om.nx:])
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i in range(args.runs):
        top.plot(time, errors[i, :, 0], color="tab:blue", alpha=0.25, lw=0.7)
    top.axhline(two_sigma[0], color="k", ls="--", label="filter ±2σ (steady state)")
    top.axhline(-two_sigma[0], color="k", ls="--")
    top.set_ylabel("d̂_x − d (m/s²)")
    top.set_ylim(-1.0, 1.0)
    top.legend(loc="upper right")
    bottom.plot(time, mean_nees, label=f"NEES of ξ, mean of {args.runs} runs")
    bottom.axhspan(low, high, color="tab:green", alpha=0.2, label="95 % χ² band")
    bottom.set_ylim(0, 3 * n)
    bottom.set_xlabel("t (s)")
    bottom.set_ylabel("NEES")
    bottom.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    settled = time >= 5.0
    inside = np.mean((mean_nees[settled] >= low) & (mean_nees[settled] <= high))
    rms = np.sqrt(np.mean(errors[:, settled] ** 2, axis=(0, 1)))
    print("| quantity | value |\n|---|---:|")
    print(f"| runs × steps | {args.runs} × {args.steps} (T_s {t} s) |")
    print(f"| mean NEES after 5 s (n = {n}) | {mean_nees[settled].mean():.2f} |")
    print(f"| 95 % χ² band of the mean | [{low:.2f}, {high:.2f}] |")
    print(f"| steps after 5 s inside the band | {100 * inside:.1f} % |")
    print(f"| RMS d̂ error after 5 s (x, y) | {rms[0]:.3f}, {rms[1]:.3f} m/s² |")
    print(f"| filter 2σ of d̂ | {two_sigma[0]:.3f} m/s² |")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
