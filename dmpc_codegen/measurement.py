"""What a vehicle's sensors (and estimator) deliver to its agent each step.

The UAV's is a :class:`UAVMeasurement`; the USV's a :class:`USVMeasurement` (a MAVLink USV
returns its x_b = [p_x, p_y, v_x, v_y] as an array: :func:`usv_state` takes either).
Per-step inputs of an agent's estimators (the USV's deck samples) join the measurement record
here, so the vehicle that produces them, the agent turn that passes them on and the agent that
uses them share one declared type.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class UAVMeasurement:
    """Measured UAV state: x_h = [p_x, p_y, u, v], x_v = [h, w]."""

    x_h: np.ndarray
    x_v: np.ndarray



@dataclass
class USVMeasurement:
    """Measured USV: its centre of motion x_b = [p_x, p_y, v_x, v_y] and the deck samples
    (:class:`~dmpc_codegen.estimation.deck.DeckMeasurement`) its deck sensor delivered since
    the last reading (empty without a deck sensor: ``landing.deck: fixed``, a MAVLink USV)."""

    x_b: np.ndarray
    deck: tuple = ()


def usv_state(measured) -> np.ndarray:
    """x_b of a USV measurement: a :class:`USVMeasurement` or x_b itself (a MAVLink USV)."""
    if isinstance(measured, USVMeasurement):
        return measured.x_b
    return np.asarray(measured, dtype=float)


def deck_samples(measured) -> tuple:
    """The deck samples of a USV measurement (none when it has no deck sensor)."""
    return measured.deck if isinstance(measured, USVMeasurement) else ()
