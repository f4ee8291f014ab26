"""The vehicle an agent flies: read the state, apply a command, hold, stop.

A :class:`Vehicle` is what an agent turn (:mod:`dmpc_codegen.turn`) talks to, in the
simulator and in a deployed agent alike. ``read_state(step)`` returns the latest measurement
at the start of step ``step`` (the record the agent takes: :mod:`dmpc_codegen.measurement`)
and ``apply(step, command)`` hands the command over, to be held until the next one;
``start_state()`` is what the handshake tells the other agent (UAV x_h, USV x_b, read now),
``standby()`` keeps the vehicle as it is while the agent waits for the start; ``hold(reason)``
ends the MPC's command for good and makes the vehicle hold where it is (a MAVLink autopilot's
hold mode); ``close(reason)`` ends the agent's flight, told why (:class:`StopReason`: a UAV
lands only after a real touchdown).

:class:`SimulatedVehicle` wraps the plant of one vehicle, as the paper's HIL tests simulated
the boat: the plant advances one sample period per step of the agent's clock, holding the
last command through any step the loop missed, so it runs in lock-step with that clock.
"""

from __future__ import annotations

import enum
from typing import Protocol

import numpy as np

from ..config import Config
from ..roles import Role
from .base import Plant, hold_acceleration
from .uav import UAVPlant
from .usv import USVPlant

PLANTS: dict[Role, type] = {Role.UAV: UAVPlant, Role.USV: USVPlant}
"""role ──► its plant class."""


class StopReason(enum.StrEnum):
    """Why an agent stopped (a deployed log's footer ``stop_reason``)."""

    LANDED = "landed"
    """The UAV's vehicle reported a plausible touchdown (:mod:`dmpc_codegen.turn`)."""
    DURATION = "duration"
    NO_PLAN_HOLD = "no_plan_hold"
    """A solve failed with no plan left: the vehicle holds and the agent stops."""
    PEER_LANDED = "uav_landed"
    PEER_DURATION = "uav_duration"
    PEER_STOPPED = "uav_stopped"
    PEER_SILENT = "uav_silent"
    """USV: nothing heard from the UAV for the silence timeout."""
    STOPPED = "stopped"
    """The caller ended the run (a simulation's ``stop``)."""
    INTERRUPTED = "interrupted"
    HANDSHAKE_FAILED = "handshake_failed"
    ERROR = "error"

    @classmethod
    def of_peer_bye(cls, bye: str) -> StopReason:
        """The USV's reason when the UAV said BYE ``bye``."""
        try:
            return cls(f"uav_{bye}")
        except ValueError:
            return cls.PEER_STOPPED

    @property
    def bye(self) -> str:
        """The BYE reason that tells the peer: landed, duration or stopped."""
        return self.value if self in (StopReason.LANDED, StopReason.DURATION) else "stopped"


class Vehicle(Protocol):
    def read_state(self, step: int): ...

    def start_state(self) -> np.ndarray:
        """The state the other agent assumes until this one's first message: x_h or x_b."""
        ...

    def standby(self) -> None:
        """Called at least every 0.1 s while the agent waits for its peer and the start: keep
        the vehicle as the take-over left it (a MAVLink autopilot needs set-points)."""
        ...

    def apply(self, step: int, command: np.ndarray) -> None: ...

    def deck_backlog(self, run_time: float | None, limit: int) -> tuple:
        """Before step 0: up to ``limit`` (oldest first) of the deck samples
        (``DeckMeasurement``) that a USV predicting its deck already has and that step 0's
        reading would otherwise carry beyond its own period's; each is delivered once.
        ``run_time``: the run's clock now (None while no start is agreed). () when none."""
        ...

    def touched_down(self) -> bool:
        """The vehicle that lands says it is on the pad now (after :meth:`read_state`): a
        simulated plant in contact, a MAVLink UAV's own fresh fix on the pad."""
        ...

    def hold(self, reason: str) -> np.ndarray | None:
        """Stop following commands for good and hold (the agent has no command left); the
        command the vehicle holds with in this step, when it knows it (None: an autopilot's
        own hold mode)."""
        ...

    def close(self, reason: StopReason) -> None:
        """The agent is done, for ``reason``."""
        ...

    def counters(self) -> dict:
        """What the vehicle's bridge counted (set-points, fail-safes, ...), for the log."""
        ...


class SimulatedVehicle:
    """A :class:`Vehicle` over a plant: steps it up to the requested step (ZOH command).

    The hold (the equivalent of an autopilot's position hold): from :meth:`hold` on, every
    step commands a = −k v within the acceleration limit and, for the UAV, w_cmd = 0 (keep
    the altitude), whatever the agent applies.
    """

    def __init__(self, plant: Plant, max_acceleration: float,
                 landing_tolerance_m: float | None = None):
        self.plant = plant
        self.step = 0
        self.command = np.zeros(plant.NU)
        self.max_acceleration = max_acceleration
        self.landing_tolerance_m = landing_tolerance_m
        """The height above the pad at which the plant is in contact (None: it never lands)."""
        self.held: str | None = None

    def _advance_to(self, step: int) -> None:
        if step < self.step:
            raise ValueError(f"time runs forward: step {step} after {self.step}")
        while self.step < step:
            if self.held:
                self.command = self._hold_command()
            self.plant.step(self.command)
            self.step += 1

    def _hold_command(self) -> np.ndarray:
        velocity = self.start_state()[2:4]
        a = hold_acceleration(velocity, self.max_acceleration)
        return np.concatenate([a, np.zeros(len(self.command) - 2)])

    def start_state(self) -> np.ndarray:
        """x_h or x_b of the plant's true state (``initial.*`` before the first step)."""
        return np.array(self.plant.exchanged_state(), dtype=float)

    def read_state(self, step: int):
        """What the plant's sensors read at the start of ``step``."""
        self._advance_to(step)
        return self.plant.measure()

    def true_state(self):
        """The plant's true state (for logs beside the measurement)."""
        return self.plant.state

    def touched_down(self) -> bool:
        """Contact is physical, not estimated: the true height is within the tolerance."""
        tolerance = self.landing_tolerance_m
        return tolerance is not None and float(self.plant.state.x_v[0]) <= tolerance

    def apply(self, step: int, command: np.ndarray) -> None:
        self._advance_to(step)
        if not self.held:
            self.command = np.array(command, dtype=float)

    def standby(self) -> None:
        """Nothing to keep alive: the plant only moves when the agent's steps advance it."""

    def deck_backlog(self, run_time: float | None, limit: int) -> tuple:
        """The plant's own clock (``run_time`` unused): the samples that arrived by one sample
        time before the next reading."""
        backlog = getattr(self.plant, "deck_backlog", None)
        return () if backlog is None else backlog(limit)

    def hold(self, reason: str) -> np.ndarray:
        """From now on the hold law; returns this step's hold command."""
        self.held = self.held or reason
        return self._hold_command()

    def close(self, reason: StopReason) -> None:
        pass

    def counters(self) -> dict:
        return {"holds": int(self.held is not None)}


def simulated_vehicle(role: Role | str, config: Config, plant: Plant | None = None
                      ) -> SimulatedVehicle:
    """The plant of ``role`` (default: at ``initial.*``); command UAV [a_x, a_y, w_cmd],
    USV [a_x, a_y]; reads a UAVMeasurement or x_b."""
    role = Role.parse(role)
    return SimulatedVehicle(plant or PLANTS[role](config), role.params(config).max_acceleration,
                            config.landing_tolerance_m if role.lands else None)


def simulated_uav(config: Config, plant: UAVPlant | None = None) -> SimulatedVehicle:
    return simulated_vehicle(Role.UAV, config, plant)


def simulated_usv(config: Config, plant: USVPlant | None = None) -> SimulatedVehicle:
    return simulated_vehicle(Role.USV, config, plant)
