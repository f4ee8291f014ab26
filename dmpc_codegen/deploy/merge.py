"""Two agent logs ──► one time series and summary.json, the same as the simulator's.

Rows are aligned on the shared iteration index (both agents start together, step k is the
same instant on both). Each merged row has the UAV's fields and the USV's true state at that
step, from which d, h_min and the safety margin are recomputed. Where a simulated vehicle
logged its ``truth`` beside what its agent measured, the truth (with the pad's position and
height) takes the state columns, so margins are relative to the moving pad.

Where the USV log has no row for a step (a tick its loop skipped) its state is propagated
with the USV plant holding the last command; after the USV log ends (the process was killed)
the boat is assumed to coast with zero input, and those rows are marked ``usv_extrapolated``.

The two logs must be of one run: same roles, algorithm and configuration digest, the same
session id where the handshake recorded one, and start instants within
:data:`START_SKEW_S` of each other.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..config import config_from_dict
from ..config.fields import MAX_STEPS
from ..errors import DmpcError
from ..plants import USVPlant, USVState
from ..record.columns import (UAV_COMMAND_NAMES, UAV_STATE_NAMES, USV_COMMAND_NAMES,
                              USV_STATE_NAMES, safety_fields, time_fields, usv_command_of,
                              usv_state_fields, usv_state_of, usv_truth_fields)
from ..record.summary import summarize
from .log import AgentLog
from .runner import config_digest

UAV_KEYS = UAV_STATE_NAMES + UAV_COMMAND_NAMES + ("uav_ms", "guard")
USV_KEYS = USV_STATE_NAMES + USV_COMMAND_NAMES + ("usv_ms",)
REQUIRED = {"uav": ("step",) + UAV_STATE_NAMES, "usv": ("step",) + USV_STATE_NAMES}
"""Keys every step row of a role's log must carry."""
HEADER_KEYS = ("role", "algorithm", "backend", "config")
START_SKEW_S = 2.0
"""Largest difference of the two logs' start instants (t0_unix) for one run; the handshake
starts both within a network latency of each other."""


class MergeError(DmpcError):
    """Two agent logs cannot be merged (damaged, or not of the same run)."""


def _check_log(log: AgentLog, role: str) -> None:
    """The header names ``role`` and every step row has that role's state keys."""
    header = log.header
    missing = [k for k in HEADER_KEYS if k not in header]
    if missing:
        raise MergeError(f"{log.path}: header has no {missing[0]!r}")
    if header["role"] != role:
        raise MergeError(f"--merge: expected the UAV log then the USV log, got "
                         f"{log.path} of the {header['role']} for the {role}")
    previous = -1
    for row in log.rows:
        absent = [k for k in REQUIRED[role] if k not in row]
        if absent:
            raise MergeError(f"{log.path}: step {row['step']} has no {absent[0]!r}")
        _check_row_values(log.path, row, role, previous)
        previous = row["step"]


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_row_values(path: str, row: dict, role: str, previous: int) -> None:
    """Numbers where numbers belong, and steps that increase within a run's length."""
    step = row["step"]
    if not previous < step <= MAX_STEPS:
        raise MergeError(f"{path}: step {step} after step {previous}: steps must increase "
                         f"and stay within {MAX_STEPS}")
    keys = REQUIRED[role][1:] + (("guard",) if "guard" in row else ())
    bad = [k for k in keys if not _is_number(row[k])]
    if bad:
        raise MergeError(f"{path}: step {step}: {bad[0]!r} is not a number ({row[bad[0]]!r})")


def _check_same_run(uav: AgentLog, usv: AgentLog):
    """The config of the run, after checking both logs belong to it."""
    a, b = uav.header, usv.header
    if a["algorithm"] != b["algorithm"]:
        raise MergeError(f"--merge: the logs are of different algorithms ({a['algorithm']}, "
                         f"{b['algorithm']})")
    try:
        configs = [config_from_dict(h["config"]) for h in (a, b)]
    except DmpcError as exc:
        raise MergeError(f"--merge: a log header holds an invalid config: {exc}") from None
    if config_digest(configs[0], a["algorithm"]) != config_digest(configs[1], b["algorithm"]):
        raise MergeError("--merge: the logs are of different runs (config digests differ)")
    if "session_id" in a and "session_id" in b and a["session_id"] != b["session_id"]:
        raise MergeError(f"--merge: the logs are of different runs (session {a['session_id']} "
                         f"and {b['session_id']})")
    t0 = [h.get("t0_unix") for h in (a, b)]
    if all(isinstance(t, (int, float)) for t in t0) and abs(t0[0] - t0[1]) > START_SKEW_S:
        raise MergeError(f"--merge: the logs are of different runs (started "
                         f"{abs(t0[0] - t0[1]):.1f} s apart)")
    return configs[0]


def _usv_track(uav_rows: list[dict], usv: AgentLog, config) -> list[tuple[dict, int]]:
    """Per UAV row: (the USV's row fields at that step, 1 if extrapolated else 0)."""
    by_step = {r["step"]: r for r in usv.rows}
    last_usv_step = max(by_step)
    plant, command, previous, truth = None, None, None, {}
    track = []
    for r in uav_rows:
        k = r["step"]
        b = by_step.get(k)
        if b is not None:
            truth = b.get("truth") or {}
            plant = USVPlant(config, USVState(usv_state_of({**b, **truth})), steps=k)
            command = usv_command_of(b)
            track.append(({**{key: b[key] for key in USV_KEYS if key in b}, **truth,
                           **_estimation_error(b, truth, USV_STATE_NAMES[:2], "usv")}, 0))
        elif plant is None:
            raise MergeError(f"{usv.path}: no USV row at or before step {k}")
        else:
            held = command if k <= last_usv_step else usv_command_of({})
            for _ in range(k - previous):
                plant.step(held)
            # The columns of the logged rows: the world's (pad) only where they had the truth,
            # or a real vehicle's run would get pad columns at its skipped ticks alone.
            track.append((usv_truth_fields(plant.state) if truth
                          else usv_state_fields(plant.state.x_b), 1))
        previous = k
    return track


def _estimation_error(measured: dict, truth: dict, keys, role: str) -> dict:
    """``{role}_est_err``: ‖measured − true‖ over ``keys`` where the log has the truth."""
    if not truth:
        return {}
    error = [measured[key] - truth[key] for key in keys]
    return {f"{role}_est_err": float(sum(e * e for e in error) ** 0.5)}


def merged_rows(uav: AgentLog, usv: AgentLog, config) -> list[dict]:
    """The run's time series: UAV rows joined with the USV's state, margins recomputed."""
    by_step = {r["step"]: r for r in usv.rows}
    rows = []
    for r, (boat, extrapolated) in zip(uav.rows, _usv_track(uav.rows, usv, config)):
        row = time_fields(r["step"], config.sample_time)
        row.update({key: r[key] for key in UAV_KEYS if key in r})
        truth = r.get("truth") or {}
        row.update(truth)  # a simulated vehicle's true state replaces what its agent measured
        row.update(_estimation_error(r, truth, ("uav_x", "uav_y", "uav_h"), "uav"))
        row.update(boat)
        row["usv_extrapolated"] = extrapolated
        row.update(safety_fields(row, config.safety))
        usv_down = by_step.get(r["step"], {}).get("link_down", 0)
        row["link_down"] = int(bool(r.get("link_down", 0) or usv_down))
        rows.append(row)
    return rows


def _link(sender: list[dict], receiver: list[dict]) -> dict:
    """Counts of one direction. A message sent at step k is due at k + 1, but a sender may
    run up to one step late (its loop skips the ticks that have passed, never more), so one
    sent in the receiver's last two steps may find it stopped: such a message is not counted
    as lost by the link. (Counting only the last step made a late sender's final message a
    loss on a loaded machine.)"""
    last = max(r["step"] for r in receiver)
    tx = sum(r.get("tx", 0) for r in sender)
    tx_due = sum(r.get("tx", 0) for r in sender if r["step"] < last - 1)
    dropped = sum(r.get("dropped", 0) for r in sender)
    rx = sum(r.get("rx", 0) for r in receiver)
    lost = max(tx_due - rx, 0)
    return {"sent": tx + dropped, "lost": dropped + lost, "injected": dropped,
            "delivered": rx, "after_receiver_stopped": tx - rx - lost}


def _deployment(uav: AgentLog, usv: AgentLog, rows: list[dict], links: dict) -> dict:
    footers = {"uav": uav.footer or {}, "usv": usv.footer or {}}
    return {
        "usv_deadline_misses": int(sum(r.get("overrun", 0) for r in usv.rows)),
        "usv_extrapolated_steps": int(sum(r["usv_extrapolated"] for r in rows)),
        "usv_stop_reason": footers["usv"].get("stop_reason", "killed (no footer)"),
        "uav_stop_reason": footers["uav"].get("stop_reason", "killed (no footer)"),
        "guard_steps": _guard_steps(uav),
        "links": links,
        **{f"{role}_{key}": footers[role].get(key) for role in ("uav", "usv")
           for key in ("latency_ms", "age_at_use_ms", "decoder", "skipped_steps",
                       "message_bytes")},
        "logs": [str(uav.path), str(usv.path)],
    }


def _guard_steps(uav: AgentLog) -> int:
    """Steps the UAV's guard held it, counted from its rows (a killed agent has no footer)."""
    return int(sum(r.get("guard", 0) for r in uav.rows))


def _agent_counters(log: AgentLog) -> dict:
    """The footer's agent counters and its no-plan holds (counted by the runner)."""
    footer = log.footer or {}
    return {**footer.get("agent", {}), "no_plan_holds": footer.get("no_plan_holds", 0)}


def merge_logs(uav_log: str | Path, usv_log: str | Path):
    """(config, rows, summary) of a deployed run from its two agent logs."""
    uav, usv = AgentLog.read(uav_log), AgentLog.read(usv_log)
    _check_log(uav, "uav")
    _check_log(usv, "usv")
    config = _check_same_run(uav, usv)
    rows = merged_rows(uav, usv, config)
    links = {"uav_to_usv": _link(uav.rows, usv.rows),
             "usv_to_uav": _link(usv.rows, uav.rows)}
    counters = {"uav": {**_agent_counters(uav), "guard_steps": _guard_steps(uav)},
                "usv": _agent_counters(usv), **links}
    summary = summarize(config, uav.header["algorithm"], uav.header["backend"], rows,
                        counters, (uav.footer or {}).get("wall_s"))
    # Deadline: the whole step (wake-up lateness + work) must end within T_s of its start.
    summary = dataclasses.replace(
        summary, deadline_misses=int(sum(r.get("overrun", 0) for r in uav.rows)),
        deployment=_deployment(uav, usv, rows, links))
    return config, rows, summary
