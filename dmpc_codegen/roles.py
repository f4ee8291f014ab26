"""The two roles, UAV and USV, as data: what differs between the vehicles is declared here once.

Code that needs a role-specific fact asks the role (``role.nu``, ``role.state_fields(...)``,
``role.setpoint_mask``) instead of branching on its name. What a role *runs* (its agent class
per algorithm, its plant) lives with that code, in one table keyed by :class:`Role`
(``agents.AGENTS``, ``plants.PLANTS``), because this module sits below both: every layer can
import it (it needs only the row columns).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from collections.abc import Callable

import numpy as np

from .errors import DmpcError
from .measurement import usv_state
from .record.columns import (UAV_COMMAND_NAMES, UAV_STATE_NAMES, USV_COMMAND_NAMES,
                             USV_STATE_NAMES, uav_command_fields, uav_state_fields,
                             uav_truth_fields, usv_command_fields, usv_state_fields,
                             usv_truth_fields)

# POSITION_TARGET_TYPEMASK bits: 1,2,4 position; 8,16,32 velocity; 64,128,256 acceleration;
# 512 force; 1024 yaw; 2048 yaw rate. A set bit means "ignore this field".
UAV_ACCELERATION_MASK = 1 + 2 + 4 + 8 + 16 + 32 + 1024 + 2048  # 3135
USV_VELOCITY_MASK = 1 + 2 + 4 + 32 + 64 + 128 + 256 + 1024 + 2048  # 3559


@dataclass(frozen=True)
class RoleSpec:
    wire_id: int
    """The sender byte of the wire header (:mod:`dmpc_codegen.deploy.codec`)."""
    nu: int
    """Command size: UAV [a_x, a_y, w_cmd], USV [a_x, a_y]."""
    start_state_dim: int
    """Size of the state the other agent assumes until the first message (x_h or x_b)."""
    state_names: tuple[str, ...]
    command_names: tuple[str, ...]
    state_fields: Callable
    """measurement ──► the row's state columns."""
    exchanged_state: Callable
    """measurement ──► the state the agents exchange (x_h, x_b) as an array."""
    truth_fields: Callable
    """true plant state ──► row fields (a deployed log's ``truth``)."""
    command_fields: Callable
    """(command, attitude) ──► the row's command columns."""
    lands: bool
    """The vehicle that lands: it stops on touchdown; the stale-plan guard is its own; the
    other vehicle stops with it (on its BYE or its silence)."""
    leads: bool
    """Leads the handshake: picks the session id (its instance nonce) and sends START."""
    tracks_desired_velocity: bool
    """Its problem (3) carries the secondary objective m_b (``usv.desired_velocity``)."""
    setpoint_mask: int
    """SET_POSITION_TARGET_LOCAL_NED type_mask: the UAV streams accelerations, the USV
    velocities (what ArduPilot Rover accepts in GUIDED)."""
    mav_system: int
    """MAVLink system id of the simulated autopilot."""


def _uav_state(measured) -> dict:
    return uav_state_fields(measured.x_h, measured.x_v)


def _uav_exchanged(measured) -> np.ndarray:
    return np.asarray(measured.x_h, dtype=float)


def _usv_exchanged(measured) -> np.ndarray:
    return usv_state(measured)


def _usv_state(measured) -> dict:
    return usv_state_fields(usv_state(measured))


def _usv_command(command, attitude=None) -> dict:
    return usv_command_fields(command)


_SPECS = {
    "uav": RoleSpec(0, 3, 4, UAV_STATE_NAMES, UAV_COMMAND_NAMES, _uav_state, _uav_exchanged,
                    uav_truth_fields,
                    uav_command_fields, True, True, False, UAV_ACCELERATION_MASK, 1),
    "usv": RoleSpec(1, 2, 4, USV_STATE_NAMES, USV_COMMAND_NAMES, _usv_state,
                    _usv_exchanged, usv_truth_fields, _usv_command, False, False, True,
                    USV_VELOCITY_MASK, 2),
}


def _of_spec(field: str, doc: str | None = None) -> property:
    """A :class:`Role` attribute that is its :class:`RoleSpec`'s ``field`` (a value, or a
    function called as a method: ``role.state_fields(measured)``)."""
    return property(lambda role: getattr(role.spec, field),
                    doc=doc or f"The role's :attr:`RoleSpec.{field}`.")


class Role(enum.StrEnum):
    """``Role("uav")`` parses a name; a role compares equal to its name and prints as it."""

    UAV = "uav"
    USV = "usv"

    @classmethod
    def parse(cls, name, what: str = "role") -> Role:
        """``name`` as a Role; DmpcError naming ``what`` and the allowed values otherwise."""
        try:
            return cls(name)
        except ValueError:
            raise DmpcError(f"{what}: must be one of {', '.join(ROLES)}, got {name!r}") from None

    @property
    def spec(self) -> RoleSpec:
        return _SPECS[self.value]

    @property
    def peer(self) -> Role:
        return Role.USV if self is Role.UAV else Role.UAV

    index = _of_spec("wire_id", "0 for the UAV, 1 for the USV: the order of every (UAV, USV) "
                                "pair.")
    nu = _of_spec("nu")
    lands = _of_spec("lands")
    leads = _of_spec("leads")
    state_fields = _of_spec("state_fields")
    exchanged_state = _of_spec("exchanged_state")
    truth_fields = _of_spec("truth_fields")
    command_fields = _of_spec("command_fields")

    def params(self, config):
        """The role's vehicle section of a config (``config.uav`` or ``config.usv``)."""
        return getattr(config, self.value)


ROLES: tuple[Role, ...] = (Role.UAV, Role.USV)
"""Both roles, UAV first (the order of every pair: agents, plans, logs, wire ids)."""
