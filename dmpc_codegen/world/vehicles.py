"""The two vehicles in their world: true motion, the deck, the wind, and what the agents see.

:class:`UAVWorld` flies the UAV (the controller's linear models, or the quadrotor) through the
wind above the moving pad; its vertical state for the agents is x_v = [h, ḣ]: the height above
the pad h = z − z_pad and its rate ḣ = w − ż_pad (what an RTK moving baseline between the two
vehicles measures, and what keeps ḣ = w of the controller's vertical model consistent over a
heaving deck; the touchdown constraint then limits the closing speed). In calm water ḣ = w.
:class:`USVWorld` moves the boat's centre of motion with the controller's model (what the USV's messages carry) and carries the
deck: heave, roll, pitch and the pad at its lever arm. Both evaluate the same sea, a
deterministic function of (config, world seed, time), so separate processes agree on it.
Each vehicle's sensors deliver noisy, delayed fixes, filtered or not (``world.sensors``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import WorldError
from ..models import uav_horizontal, uav_vertical, usv
from .estimation import StateEstimate
from ..config.world import WorldParams
from .quadrotor import QuadrotorPlant
from .sea import DeckState, Sea, boat_course
from .streams import world_rng
from .wind import Wind


def world_seed(config, world: WorldParams) -> int:
    """The seed of the world's streams: ``world.seed``, or the run's seed when null."""
    return config.seed if world.seed is None else world.seed


def run_sea(config, world: WorldParams) -> tuple[Sea, float]:
    """(the run's sea, the boat's fixed heading ψ) — identical in every process."""
    speed, heading = boat_course(config.usv.desired_velocity)
    return Sea(world.sea, world_rng(world_seed(config, world), "sea"), speed, heading), heading


@dataclass(frozen=True)
class UAVState:
    x_h: np.ndarray
    """[p_x, p_y, u, v]."""
    x_v: np.ndarray
    """[h, ḣ]: height above the pad and its rate (w − ż_pad)."""
    altitude: float
    """z (m) above the calm water line."""
    vertical_speed: float
    """w (m/s): the UAV's own vertical speed."""
    attitude: tuple[float, float]
    """(φ, θ) (rad): the quadrotor's roll and pitch; (0, 0) for the linear model."""
    wind: np.ndarray
    """Wind velocity (m/s) over the last step."""

    def copy(self) -> UAVState:
        return UAVState(self.x_h.copy(), self.x_v.copy(), self.altitude, self.vertical_speed,
                        self.attitude, self.wind.copy())


class _LinearUAV:
    """The controller's own models, with the wind entering through the horizontal drag."""

    def __init__(self, config, x_h, z_w):
        self.h, self.v = uav_horizontal(config), uav_vertical(config)
        self.drag = np.asarray(config.uav.drag, dtype=float)
        self.x_h, self.z_w = np.array(x_h, dtype=float), np.array(z_w, dtype=float)

    def step(self, command, wind):
        a = command[:2] if not wind.any() else command[:2] + self.drag * wind[:2]
        self.x_h, self.z_w = self.h.step(self.x_h, a), self.v.step(self.z_w, command[2:3])

    def read(self):
        return self.x_h.copy(), float(self.z_w[0]), float(self.z_w[1]), (0.0, 0.0)


class _Quadrotor:
    def __init__(self, config, params, x_h, z_w):
        self.q = QuadrotorPlant(config, params, [x_h[0], x_h[1], z_w[0]],
                                [x_h[2], x_h[3], z_w[1]])

    def step(self, command, wind):
        self.q.step(command, wind)

    def read(self):
        x = self.q.x
        return x[[0, 1, 3, 4]].copy(), float(x[2]), float(x[5]), (float(x[6]), float(x[7]))


def check_finite(vehicle: str, step: int, sample_time: float, *values) -> None:
    """A non-finite true state stops the run here, naming the world (not, a step later, the
    solver that was handed it)."""
    if not all(np.isfinite(v).all() for v in values):
        raise WorldError(f"world: the simulated {vehicle}'s true state is not finite at "
                         f"t = {step * sample_time:g} s (step {step}): the world's physics "
                         f"diverged (world.uav, world.wind, world.sea)")


def _estimators(config, world: WorldParams, models, initial, stream: str, steps: int):
    """The vehicle's sensors, from step ``steps`` on (a vehicle may start mid-run)."""
    rng = world_rng(world_seed(config, world), stream)
    return [StateEstimate(m, world.sensors, x0, rng, steps) for m, x0 in zip(models, initial)]


class UAVWorld:
    """The true UAV; ``step(command)`` advances T_s, ``estimate()`` is what its agent gets.

    It starts at ``x_v = [h, w]``: the height above the pad and its own vertical speed in the
    world frame (the config's initial velocity), so a UAV at rest over a heaving deck is at
    rest, not launched with the deck's speed; its agent's ḣ starts at w − ż_pad."""

    def __init__(self, config, world: WorldParams, x_h, x_v, steps: int = 0):
        self.config, self.world, self.ts, self.steps = config, world, config.sample_time, steps
        self.sea, _ = run_sea(config, world)
        self.wind = Wind(world.wind, world_rng(world_seed(config, world), "wind"), self.ts)
        self.last_wind = np.zeros(3)
        deck = self.pad(self.steps)
        z_w = [x_v[0] + float(deck.pad_height), x_v[1]]
        self.body = (_Quadrotor(config, world.uav, x_h, z_w) if world.uav.model == "quadrotor"
                     else _LinearUAV(config, x_h, z_w))
        relative = np.array([x_v[0], x_v[1] - float(deck.pad_vertical_speed)])
        self.sensors = _estimators(config, world, (uav_horizontal(config), uav_vertical(config)),
                                   (np.asarray(x_h, float), relative), "sensors.uav", steps)
        self._observe()

    def pad(self, step: int) -> DeckState:
        return self.sea.deck_at(step * self.ts)

    @property
    def truth(self) -> UAVState:
        x_h, z, w, attitude = self.body.read()
        deck = self.pad(self.steps)
        x_v = np.array([z - float(deck.pad_height), w - float(deck.pad_vertical_speed)])
        return UAVState(x_h, x_v, z, w, attitude, self.last_wind.copy())

    def step(self, command: np.ndarray) -> None:
        command = np.asarray(command, dtype=float)
        for sensor, u in zip(self.sensors, (command[:2], command[2:3])):
            sensor.applied(self.steps, u)
        x_h, z, w, _ = self.body.read()
        velocity = np.array([x_h[2], x_h[3], w])
        self.last_wind = self.wind.sample(z, velocity)
        self.body.step(command, self.last_wind)
        self.steps += 1
        x_h, z, w, _ = self.body.read()
        check_finite("UAV", self.steps, self.ts, x_h, z, w, self.pad(self.steps).pad_height)
        self._observe()

    def _observe(self) -> None:
        truth = self.truth
        for sensor, x in zip(self.sensors, (truth.x_h, truth.x_v)):
            sensor.observe(self.steps, x)

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """(x̂_h, x̂_v): the agent's view of [p_x, p_y, u, v] and [h, ḣ]."""
        return self.sensors[0].value.copy(), self.sensors[1].value.copy()


def sea_push(config, sea) -> np.ndarray:
    """The sea's constant acceleration on the boat (m/s²): k_d·c from the current c (drag acts
    on the speed through the water) plus the mean wave drift along the waves' direction."""
    push = np.asarray(config.usv.drag, dtype=float) * np.asarray(sea.current_mps, dtype=float)
    heading = np.deg2rad(sea.direction_deg)
    drift = sea.wave_drift_mps2_per_m2 * sea.significant_wave_height_m**2
    return push + drift * np.array([np.cos(heading), np.sin(heading)])


@dataclass(frozen=True)
class USVState:
    x_b: np.ndarray
    """Centre of motion [p_x, p_y, v_x, v_y] (what the MPC aims at)."""
    pad_xy: np.ndarray | None = None
    """Pad centre, horizontal (m): the centre of motion plus the rotated lever arm (None: a
    state read from a log, the pad at the centre of motion)."""
    deck: DeckState | None = None
    """Heave, roll, pitch, pad height and vertical speed now (None: calm)."""

    def copy(self) -> USVState:
        pad = None if self.pad_xy is None else self.pad_xy.copy()
        return USVState(self.x_b.copy(), pad, self.deck)


class USVWorld:
    """The true boat and its deck; ``estimate()`` is what its agent gets."""

    def __init__(self, config, world: WorldParams, x_b, steps: int = 0):
        self.ts, self.steps = config.sample_time, steps
        self.model = usv(config)
        self.sea, heading = run_sea(config, world)
        self._offset = self.sea.pad_offset(heading)
        self.x_b = np.array(x_b, dtype=float)
        self.push = sea_push(config, world.sea)
        self.sensor, = _estimators(config, world, (self.model,), (self.x_b,), "sensors.usv",
                                   steps)
        self.sensor.observe(self.steps, self.x_b)

    @property
    def truth(self) -> USVState:
        deck = self.sea.deck_at(self.steps * self.ts)
        return USVState(self.x_b.copy(), self.x_b[:2] + self._offset, deck)

    def step(self, command: np.ndarray) -> None:
        command = np.asarray(command, dtype=float)
        self.sensor.applied(self.steps, command)
        applied = command if not self.push.any() else command + self.push
        self.x_b = self.model.step(self.x_b, applied)
        self.steps += 1
        deck = self.sea.deck_at(self.steps * self.ts)
        check_finite("USV", self.steps, self.ts, self.x_b, deck.pad_height, deck.roll,
                     deck.pitch)
        self.sensor.observe(self.steps, self.x_b)

    def estimate(self) -> np.ndarray:
        return self.sensor.value.copy()
