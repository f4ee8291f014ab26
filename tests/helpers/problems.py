"""Random θ of every problem, with the config and precise solver settings they are drawn for
(the problem tests and bench horizon's condensed-baseline test use the same draws)."""

import numpy as np

from dmpc_codegen.config import SolverParams, config_from_dict
from dmpc_codegen.safety import landing_allowed

N = 12
# eps 1e-6 + polishing: every one of 300 vertical draws solves (1e-9 hit max_iter on ~2 %).
PRECISE = SolverParams(eps_abs=1e-6, eps_rel=1e-6, max_iter=20000, polish=True)
CONFIG = config_from_dict({"usv": {"desired_velocity": [0.5, -0.3]}, "safety": {"backoff_m": 0.05}})


def random_theta(name: str, rng: np.random.Generator) -> dict:
    """θ draws that make input, speed, safety and touchdown constraints active."""
    def planar():
        return np.concatenate([rng.uniform(-8, 8, 2), rng.uniform(-4, 4, 2)])

    def trajectory():
        start, end = rng.uniform(-10, 10, 2), rng.uniform(-10, 10, 2)
        x = np.zeros((N + 1, 4))
        x[:, :2] = np.linspace(start, end, N + 1) + rng.normal(0, 0.3, (N + 1, 2))
        x[:, 2:] = rng.normal(0, 1, (N + 1, 2))
        return x

    if name == "centralized":
        return {"x0_h": planar(), "x0_b": planar(), "v_des": rng.uniform(-1, 1, 2)}
    if name == "distributed_uav":
        return {"x0": planar(), "x_other": trajectory()}
    if name == "distributed_usv":
        return {"x0": planar(), "x_other": trajectory(), "v_des": rng.uniform(-1, 1, 2)}
    if name == "vertical":
        if rng.uniform() < 0.5:  # approach: the safety ramp and speed bounds bind
            d = np.abs(np.linspace(rng.uniform(0, 5), rng.uniform(0, 3), N + 1))
            x0 = [rng.uniform(0.2, 6), rng.uniform(-1.2, 0.5)]
        else:  # final descent over the deck: the touchdown constraint binds
            d = rng.uniform(0, 1, N + 1)
            x0 = [rng.uniform(0.05, 1.5), rng.uniform(-1.0, -0.3)]
        return {"x0": np.array(x0), "d": d, "b": landing_allowed(d, CONFIG.safety)}
    if name == "inner_v":  # a reference through the safety region: its rows bind
        h_ref = np.linspace(rng.uniform(2, 6), rng.uniform(0, 3), N + 1)
        return {"x0": np.array([h_ref[0], rng.uniform(-1, 0)]),
                "x_ref": np.column_stack([h_ref, rng.normal(-0.5, 0.3, N + 1)]),
                "u_ref": rng.normal(-0.5, 0.3, (N, 1)),
                "d": np.abs(np.linspace(rng.uniform(1, 5), rng.uniform(0, 3), N + 1))}
    return {"x0": rng.normal(0, 2, 4), "x_ref": rng.normal(0, 3, (N + 1, 4)),
            "u_ref": rng.normal(0, 2, (N, 2))}
