"""The time-series row: one dict per step, its columns declared once here.

A row is what timeseries.csv holds per line and what a deployed agent logs per step (the
log adds the :data:`LOG_COLUMNS`). The simulator, the agents' runner and the log merge build
rows with the ``*_fields`` functions below; readers (plots, the merge, exporters) look the
columns up here for their units and meaning. Row ``k`` holds the state at the start of step
k and the commands applied during it; the final row holds the final state only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import SafetyParams
from ..measurement import usv_state
from ..safety import min_height


@dataclass(frozen=True)
class Column:
    name: str
    unit: str
    doc: str


def _columns(*specs: tuple[str, str, str]) -> tuple[Column, ...]:
    return tuple(Column(*spec) for spec in specs)


TIME = _columns(("t", "s", "time since the start, k·T_s"), ("step", "", "iteration index k"))
UAV_STATE = _columns(("uav_x", "m", "UAV p_x"), ("uav_y", "m", "UAV p_y"),
                     ("uav_h", "m", "UAV height above the deck h"),
                     ("uav_vx", "m/s", "UAV velocity u"), ("uav_vy", "m/s", "UAV velocity v"),
                     ("uav_w", "m/s", "rate ḣ of the height above the deck (the UAV's vertical "
                      "speed w in calm water)"))
USV_STATE = _columns(("usv_x", "m", "USV p_x"), ("usv_y", "m", "USV p_y"),
                     ("usv_vx", "m/s", "USV v_x"), ("usv_vy", "m/s", "USV v_y"))
SAFETY = _columns(("d", "m", "horizontal distance between the vehicles"),
                  ("h_min", "m", "lowest safe height h_min(d) of the safety region"),
                  ("margin", "m", "h − h_min(d); negative inside the danger region"))
STATUS = _columns(("link_down", "", "1 inside a configured dropout window"),
                  ("guard", "", "1 when the stale-plan guard replaced the UAV command"),
                  ("no_plan", "", "1 when an agent had no plan left: its command was not "
                   "applied, the vehicle held (the command columns show the hold)"),
                  ("uav_ms", "ms", "UAV agent iteration time"),
                  ("usv_ms", "ms", "USV agent iteration time"))
UAV_COMMAND = _columns(("a_x", "m/s²", "UAV commanded acceleration a*_x"),
                       ("a_y", "m/s²", "UAV commanded acceleration a*_y"),
                       ("w_cmd", "m/s", "UAV commanded vertical speed"),
                       ("roll", "rad", "UAV roll set-point φ_cmd"),
                       ("pitch", "rad", "UAV pitch set-point θ_cmd"))
USV_COMMAND = _columns(("usv_a_x", "m/s²", "USV commanded acceleration a_x"),
                       ("usv_a_y", "m/s²", "USV commanded acceleration a_y"))
WORLD = _columns(
    ("uav_z", "m", "UAV altitude z above the calm water line"),
    ("uav_vz", "m/s", "UAV's own vertical speed w"),
    ("uav_roll", "rad", "UAV true roll φ (0 for the linear model)"),
    ("uav_pitch", "rad", "UAV true pitch θ (0 for the linear model)"),
    ("wind_x", "m/s", "wind velocity x over the step"), ("wind_y", "m/s", "wind velocity y"),
    ("wind_z", "m/s", "wind velocity z"),
    ("pad_x", "m", "pad centre p_x (the USV's centre of motion plus the lever arm)"),
    ("pad_y", "m", "pad centre p_y"), ("pad_z", "m", "pad height z_pad above the calm water line"),
    ("pad_vz", "m/s", "pad vertical speed ż_pad"), ("pad_tilt", "deg", "pad tilt"),
    ("uav_est_err", "m", "‖measured − true‖ of the UAV's [p_x, p_y, h] as its agent got it"),
    ("usv_est_err", "m", "‖measured − true‖ of the USV's [p_x, p_y] as its agent got it"))
"""The world's quantities (see :mod:`dmpc_codegen.world`); calm and exact at its defaults."""
DECK = _columns(
    ("deck_floor", "m", "landing.deck: predicted: the UAV's floor above the predicted pad "
     "(the decision height while it waits for a window, 0 after it commits)"),
    ("deck_pad_z", "m", "landing.deck: predicted: the forecast pad height now, as the UAV "
     "got it (0 without a usable forecast)"))
"""The UAV's touchdown timing (:mod:`dmpc_codegen.agents.deck`); absent with ``fixed``."""
DISTURBANCE = _columns(
    ("uav_dist_x", "m/s²", "UAV agent's estimated acceleration disturbance, x (wind)"),
    ("uav_dist_y", "m/s²", "UAV agent's estimated acceleration disturbance, y"),
    ("uav_dist_z", "m/s²", "UAV agent's estimated disturbance of its vertical loop"),
    ("usv_dist_x", "m/s²", "USV agent's estimated acceleration disturbance, x (current, drift)"),
    ("usv_dist_y", "m/s²", "USV agent's estimated acceleration disturbance, y"))
"""The agents' offset-free estimates (``estimation.disturbance: on``; absent otherwise)."""
MERGE = _columns(("usv_extrapolated", "", "1 where the merge propagated the USV model "
                  "(no USV log row for this step)"),)
ROW_COLUMNS = (TIME + UAV_STATE + USV_STATE + SAFETY + STATUS + UAV_COMMAND + USV_COMMAND
               + WORLD + DISTURBANCE + DECK + MERGE)
"""Every column of timeseries.csv, in file order."""

LOG_COLUMNS = _columns(
    ("rx", "", "messages accepted this step"), ("rejected", "", "messages rejected this step"),
    ("late_ms", "ms", "wake-up lateness of the step"), ("overrun", "", "1 if the step's work "
     "ended more than T_s after its start time"), ("tx", "", "messages put on the wire"),
    ("dropped", "", "messages dropped by fault injection"),
    ("latency_ms", "ms", "largest send-to-arrival latency of this step's messages"),
    ("plan_age", "steps", "k minus the newest peer step heard"),
    ("truth", "", "simulated vehicles: the true state as row fields, beside the measured "
     "state columns the agent used"))
"""Columns only a deployed agent's log rows carry (beside ``type``)."""

COLUMNS = {c.name: c for c in ROW_COLUMNS + LOG_COLUMNS}


def _names(group: tuple[Column, ...]) -> tuple[str, ...]:
    return tuple(c.name for c in group)


UAV_STATE_NAMES, USV_STATE_NAMES = _names(UAV_STATE), _names(USV_STATE)
UAV_COMMAND_NAMES, USV_COMMAND_NAMES = _names(UAV_COMMAND), _names(USV_COMMAND)
ROW_NAMES = _names(ROW_COLUMNS)


def time_fields(step: int, sample_time: float) -> dict:
    return {"t": step * sample_time, "step": step}


def uav_state_fields(x_h: np.ndarray, x_v: np.ndarray) -> dict:
    """x_h = [p_x, p_y, u, v], x_v = [h, w] ──► the UAV state columns."""
    return dict(zip(UAV_STATE_NAMES, (x_h[0], x_h[1], x_v[0], x_h[2], x_h[3], x_v[1])))


def usv_state_fields(x_b: np.ndarray) -> dict:
    """x_b = [p_x, p_y, v_x, v_y] ──► the USV state columns."""
    return dict(zip(USV_STATE_NAMES, x_b))


def usv_state_of(row: dict) -> np.ndarray:
    """The USV state x_b of a row (inverse of :func:`usv_state_fields`)."""
    return np.array([row[name] for name in USV_STATE_NAMES], dtype=float)


def uav_command_fields(command, attitude) -> dict:
    """[a_x, a_y, w_cmd] and (φ_cmd, θ_cmd) ──► the UAV command columns."""
    return dict(zip(UAV_COMMAND_NAMES, (*command, *attitude)))


def usv_command_fields(command) -> dict:
    return dict(zip(USV_COMMAND_NAMES, command))


def usv_command_of(row: dict) -> np.ndarray:
    """The USV command of a row; zero where none was applied (a state-only row)."""
    return np.array([row.get(name, 0.0) for name in USV_COMMAND_NAMES], dtype=float)


_DISTURBANCE_INFO = {"disturbance_h": ("uav_dist_x", "uav_dist_y"),
                     "disturbance_v": ("uav_dist_z",),
                     "disturbance_b": ("usv_dist_x", "usv_dist_y")}


def disturbance_fields(info: dict) -> dict:
    """An agent step's disturbance estimates (``StepOutput.info``) ──► the DISTURBANCE columns
    (none when the agent keeps no estimate)."""
    return {name: float(value) for key, names in _DISTURBANCE_INFO.items() if key in info
            for name, value in zip(names, info[key])}


def uav_world_fields(uav) -> dict:
    """The UAV's WORLD columns from its plant state (true values)."""
    return {"uav_z": uav.altitude, "uav_vz": uav.vertical_speed,
            "uav_roll": uav.attitude[0], "uav_pitch": uav.attitude[1],
            **dict(zip(("wind_x", "wind_y", "wind_z"), uav.wind))}


def usv_world_fields(usv) -> dict:
    """The pad's WORLD columns from the USV plant state (true values)."""
    deck = usv.deck
    return {"pad_x": usv.pad_xy[0], "pad_y": usv.pad_xy[1], "pad_z": float(deck.pad_height),
            "pad_vz": float(deck.pad_vertical_speed), "pad_tilt": float(np.degrees(deck.tilt))}


def world_fields(uav, usv) -> dict:
    """The WORLD columns of a UAV and a USV plant state (true values)."""
    return {**uav_world_fields(uav), **usv_world_fields(usv)}


def uav_truth_fields(uav) -> dict:
    """A UAV plant's true state as row fields (a deployed log's ``truth``)."""
    return {**uav_state_fields(uav.x_h, uav.x_v), **uav_world_fields(uav)}


def usv_truth_fields(usv) -> dict:
    """A USV plant's true state as row fields (a deployed log's ``truth``)."""
    return {**usv_state_fields(usv.x_b), **usv_world_fields(usv)}


def estimation_error_fields(uav_true, uav_measured, usv_true, usv_measured) -> dict:
    """uav_est_err, usv_est_err: how far the agents' view is from the truth."""
    uav = np.append(uav_measured.x_h[:2] - uav_true.x_h[:2],
                    uav_measured.x_v[0] - uav_true.x_v[0])  # np.r_ costs ~10× more per step
    usv = usv_state(usv_measured)[:2] - usv_true.x_b[:2]
    return {"uav_est_err": float(np.linalg.norm(uav)), "usv_est_err": float(np.linalg.norm(usv))}


def safety_fields(row: dict, safety: SafetyParams) -> dict:
    """d, h_min(d) and the margin h − h_min(d), from a row's UAV and pad (or USV) columns.

    d is measured to the pad centre (``pad_x``, ``pad_y``) where the row has it, and h is the
    height above the pad: the safety region moves with the deck."""
    pad_x, pad_y = row.get("pad_x", row["usv_x"]), row.get("pad_y", row["usv_y"])
    d = float(np.linalg.norm([row["uav_x"] - pad_x, row["uav_y"] - pad_y]))
    h_min = float(min_height(d, safety))
    return {"d": d, "h_min": h_min, "margin": row["uav_h"] - h_min}


def unknown_columns(rows: list[dict]) -> list[str]:
    """Keys of ``rows`` that are not declared in :data:`ROW_COLUMNS`."""
    known = set(ROW_NAMES)
    return sorted({key for row in rows for key in row} - known)
