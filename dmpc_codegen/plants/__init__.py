"""The simulated vehicles: a plant owns its vehicle's true state, steps it with a command held
over one sample period T_s, and says what its sensors read.

Used by the simulator (both plants), the deployed agents' simulated vehicles (one plant each)
and the log merge (the USV plant propagates the boat where its log has no row). Below sim
and deploy in the layering: plants import config, models and the agents' measurement type.
"""

from .base import Plant
from .uav import UAVPlant, UAVState
from .usv import USVPlant, USVState

__all__ = ["Plant", "UAVPlant", "UAVState", "USVPlant", "USVState"]
