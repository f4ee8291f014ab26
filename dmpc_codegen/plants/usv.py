"""The USV plant: the boat's centre of motion on the controller's own model, and its deck.

Command [a_x, a_y]. The centre of motion x_b = [p_x, p_y, v_x, v_y] is what the USV's
messages carry and what the MPC aims at; the deck (heave, roll, pitch and the pad at its lever
arm, ``config.world.sea``) belongs to the world. The measurement is x_b through the boat's
sensors (exact at the world's defaults), with ``landing.deck: predicted`` also the samples the
USV's deck sensor (``world.sensors.deck``) delivered by the time of the reading.
"""

from __future__ import annotations

import numpy as np

from ..config import Config
from ..measurement import USVMeasurement
from ..world.deck_sensor import run_deck_sensor
from ..world.vehicles import USVState, USVWorld


class USVPlant:
    """x_b⁺ = A_b x_b + B_b a, with the deck moving in the run's sea."""

    NU = 2

    def __init__(self, config: Config, state: USVState | None = None, steps: int = 0):
        self.sample_time = config.sample_time
        x_b = state.x_b if state else config.initial.x_b()
        self.world = USVWorld(config, config.world, x_b, steps)
        self.model = self.world.model
        # Only a USV that predicts its deck samples it (50 Hz of sea evaluations otherwise
        # wasted); its noise has its own stream, so the other sensors are untouched.
        self.deck_sensor = (run_deck_sensor(config, config.world)
                            if config.landing.deck == "predicted" else None)

    @property
    def steps(self) -> int:
        return self.world.steps

    @property
    def state(self) -> USVState:
        return self.world.truth

    def exchanged_state(self) -> np.ndarray:
        """The true x_b: the state the agents exchange (a simulated vehicle's start state)."""
        return self.world.truth.x_b

    def step(self, command: np.ndarray) -> None:
        self.world.step(command)

    def measure(self) -> USVMeasurement:
        deck = () if self.deck_sensor is None else tuple(
            self.deck_sensor.read(self.steps * self.sample_time))
        return USVMeasurement(self.world.estimate(), deck)

    def deck_backlog(self, limit: int) -> tuple:
        """The oldest ``limit`` undelivered deck samples that arrived by one sample time before
        the next reading: what a deployed USV ingests before step 0, so that the reading of
        step k still holds the samples that arrived in ((k−1)·T_s, k·T_s] only."""
        if self.deck_sensor is None:
            return ()
        return tuple(self.deck_sensor.read((self.steps - 1) * self.sample_time, limit))
