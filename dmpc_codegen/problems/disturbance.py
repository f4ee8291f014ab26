"""Offset-free prediction: an estimated acceleration disturbance d̂ in a problem's dynamics.

With ``estimation.disturbance: on`` every problem's θ gains the field ``disturbance`` (one
acceleration, m/s², per velocity state of its models; the centralized problem's is
[UAV x, y, USV x, y]) and its dynamics become x[k+1] = A x[k] + B u[k] + E d̂ λᵏ, with E
the exact ZOH of the acceleration on the velocity states and λ = exp(−T_s/τ) (λ = 1: held
constant over the horizon, the standard offset-free construction).

Offset-free also needs the cost to leave the compensating input alone: holding a state
against d takes u_s = −B⁺E d (the disturbance is matched: E's columns lie in B's range), so
the input cost of (1), (2) and (3) is taken on u − u_s (r‖u‖² otherwise trades a steady
offset against effort). The inner problems (4) already weigh u − u_ref, whose reference
comes from an outer plan that compensates.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import scipy.linalg

from ..config import Config
from ..models import VELOCITY_STATES, disturbance_matrix, model_for
from ..qp import StageSpec

DISTURBANCE_MODELS = {
    "centralized": ("h", "b"), "distributed_uav": ("h",), "distributed_usv": ("b",),
    "vertical": ("v",), "inner_h": ("h",), "inner_b": ("b",), "inner_v": ("v",),
}
"""Which models' velocity states each problem's ``disturbance`` field covers, in order."""


def disturbance_size(name: str) -> int:
    """Entries of problem ``name``'s θ field ``disturbance``."""
    return sum(len(VELOCITY_STATES[sigma]) for sigma in DISTURBANCE_MODELS[name])


def decay_factor(config: Config) -> float:
    """λ per step of the predicted disturbance (1: constant)."""
    tau = config.estimation.disturbance_time_constant_s
    return 1.0 if tau is None else float(np.exp(-config.sample_time / tau))


def with_disturbance(spec: StageSpec, config: Config) -> StageSpec:
    """``spec`` with the θ field ``disturbance`` entering its dynamics affinely."""
    E = scipy.linalg.block_diag(*[disturbance_matrix(model_for(sigma, config))
                                  for sigma in DISTURBANCE_MODELS[spec.name]])
    if E.shape[0] != spec.nx:
        raise AssertionError(f"{spec.name}: disturbance rows {E.shape[0]} != n_x {spec.nx}")
    decay, size = decay_factor(config), E.shape[1]
    shapes, nominal = spec.theta_shapes, spec.nominal
    if not spec.name.startswith("inner_"):
        spec = _input_cost_net_of_compensation(spec, E, decay)

    def theta_shapes(N):
        return shapes(N) + [("disturbance", (size,))]

    own_drift = spec.drift

    def drift(fields, N):
        powers = ca.DM(decay ** np.arange(N)).T
        pushed = ca.mtimes(ca.DM(E), fields["disturbance"]) @ powers
        return pushed if own_drift is None else own_drift(fields, N) + pushed

    def nominal_with(N):
        return nominal(N) | {"disturbance": np.zeros(size)}

    return dataclasses.replace(spec, theta_shapes=theta_shapes, nominal=nominal_with,
                               drift=drift)


def _input_cost_net_of_compensation(spec: StageSpec, E: np.ndarray, decay: float) -> StageSpec:
    """The stage cost on u − u_s(d̂ λᵏ), u_s = −B⁺E d̂ (the stage parameter gains d̂ λᵏ)."""
    compensation = -np.linalg.pinv(spec.B) @ E
    if not np.allclose(spec.B @ compensation, -E, atol=1e-12):
        raise AssertionError(f"{spec.name}: the disturbance is not matched by the inputs")
    n_p, nx, nu, nd = spec.n_stage_param, spec.nx, spec.nu, E.shape[1]
    cost, constraints, assemble = spec.cost, spec.constraints, spec.assemble

    def shifted_cost(w, p):
        u_s = ca.mtimes(ca.DM(compensation), p[n_p:n_p + nd])
        return cost(ca.vertcat(w[:nx], w[nx:nx + nu] - u_s, w[nx + nu:]), p[:n_p])

    def unshifted_constraints(w, p):
        return constraints(w, p[:n_p])

    def assemble_with(fields, N):
        x0, params = assemble(fields, N)
        powers = ca.DM(decay ** np.minimum(np.arange(N + 1), N - 1)).T
        return x0, ca.vertcat(params, fields["disturbance"] @ powers)

    return dataclasses.replace(spec, n_stage_param=n_p + nd, cost=shifted_cost,
                               constraints=unshifted_constraints, assemble=assemble_with)
