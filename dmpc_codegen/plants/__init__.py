"""The simulated vehicles: a plant owns its vehicle's true state, steps it with a command held
over one sample period T_s, and says what its sensors read; a :class:`Vehicle` is what an
agent turn flies (a simulated one over a plant here, a MAVLink autopilot in :mod:`..mavlink`).

Used by the simulator (both plants), the deployed agents' simulated vehicles (one plant each)
and the log merge (the USV plant propagates the boat where its log has no row). Below sim
and deploy in the layering: plants import config, roles, models, the measurement type and
the world.
"""

from .base import Plant
from .uav import UAVPlant, UAVState
from .usv import USVPlant, USVState
from .vehicle import (PLANTS, SimulatedVehicle, StopReason, Vehicle, simulated_uav,
                      simulated_usv, simulated_vehicle)

__all__ = ["PLANTS", "Plant", "SimulatedVehicle", "StopReason", "UAVPlant", "UAVState",
           "USVPlant", "USVState", "Vehicle", "simulated_uav", "simulated_usv",
           "simulated_vehicle"]
