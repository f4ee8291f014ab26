"""Section ``estimation:``: what the agents estimate beyond the measured state.

``disturbance: on`` gives each agent an offset-free disturbance estimate (Pannocchia &
Rawlings 2003; Maeder, Borrelli & Morari 2009): a constant acceleration per velocity state of
its own vehicle — wind on the UAV's horizontal and vertical loops, current and wave drift on
the USV — estimated from its measured states and applied commands, and entering every
prediction model of problems (1)–(4) affinely, x[k+1] = A x[k] + B u[k] + E d̂[k].
"""

from __future__ import annotations

from typing import Annotated, Literal

from .fields import ConfigModel, Range


class EstimationParams(ConfigModel):
    """Offset-free disturbance estimation (off: the paper's disturbance-free models)."""

    disturbance: Literal["off", "on"] = "off"
    """``off``: the paper's models, θ without a disturbance field; ``on``: an acceleration
    disturbance per velocity state is estimated and predicted (θ field ``disturbance``)."""
    disturbance_sigma_mps2: Annotated[float, Range(gt=0, le=100.0)] = 0.2
    """σ (m/s² per √s) of the random walk the estimator assumes for the disturbance: larger
    follows gusts faster and passes more measurement noise."""
    disturbance_time_constant_s: Annotated[float, Range(gt=0, le=1e6)] | None = None
    """How the estimate is predicted over the horizon: null holds it constant (the standard
    offset-free construction); a time constant τ decays it as exp(−t/τ)."""
