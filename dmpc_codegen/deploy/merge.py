"""Two agent logs ──► one time series and summary.json, the same as the simulator's.

Rows are aligned on the shared iteration index (both agents start together, step k is the
same instant on both). Each merged row has the UAV's fields and the USV's true state at that
step, from which d, h_min and the safety margin are recomputed. Where the USV log has no row
for a step (a tick its loop skipped) its state is propagated with the boat model holding the
last command; after the USV log ends (the process was killed) the boat is assumed to coast
with zero input, and those rows are marked ``usv_extrapolated``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..config import config_from_dict
from ..errors import DmpcError
from ..models import usv as usv_model
from ..safety import min_height
from ..sim.summary import summarize
from .runner import LOG_FORMAT

UAV_KEYS = ("uav_x", "uav_y", "uav_h", "uav_vx", "uav_vy", "uav_w", "a_x", "a_y", "w_cmd",
            "roll", "pitch", "uav_ms", "guard")
USV_KEYS = ("usv_x", "usv_y", "usv_vx", "usv_vy", "usv_a_x", "usv_a_y", "usv_ms")


def read_log(path: str | Path) -> dict:
    """{'header', 'rows', 'footer'} of an agent log; a truncated last line is ignored."""
    path = Path(path)
    if not path.is_file():
        raise DmpcError(f"{path}: no such agent log")
    header, footer, rows = None, None, []
    for number, line in enumerate(path.read_text().splitlines(), 1):
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue  # the process died while writing this line
        kind = record.get("type") if isinstance(record, dict) else None
        if kind == "header":
            header = record
        elif kind == "step":
            rows.append(record)
        elif kind == "footer":
            footer = record
    if header is None or header.get("format") != LOG_FORMAT:
        raise DmpcError(f"{path}: not an agent log (no {LOG_FORMAT} header; did the agent start?)")
    if not rows:
        raise DmpcError(f"{path}: the agent log has no steps")
    return {"header": header, "rows": rows, "footer": footer, "path": str(path)}


def _link(sender: list[dict], receiver: list[dict]) -> dict:
    """Counts of one direction. A message sent at step k is due at k + 1: one due after the
    receiver's last step found nobody listening, and is not counted as lost by the link."""
    last = max(r["step"] for r in receiver)
    tx = sum(r.get("tx", 0) for r in sender)
    tx_due = sum(r.get("tx", 0) for r in sender if r["step"] < last)
    dropped = sum(r.get("dropped", 0) for r in sender)
    rx = sum(r.get("rx", 0) for r in receiver)
    return {"sent": tx + dropped, "lost": dropped + max(tx_due - rx, 0), "injected": dropped,
            "delivered": rx, "after_receiver_stopped": tx - tx_due}


def merge_logs(uav_log: str | Path, usv_log: str | Path):
    """(config, rows, summary) of a deployed run from its two agent logs."""
    uav, usv = read_log(uav_log), read_log(usv_log)
    if uav["header"]["role"] != "uav" or usv["header"]["role"] != "usv":
        raise DmpcError(f"--merge: expected the UAV log then the USV log, got "
                        f"{uav['header']['role']} and {usv['header']['role']}")
    config = config_from_dict(uav["header"]["config"])
    algorithm = uav["header"]["algorithm"]
    if usv["header"]["algorithm"] != algorithm:
        raise DmpcError(f"--merge: the logs are of different algorithms ({algorithm}, "
                        f"{usv['header']['algorithm']})")
    boat = usv_model(config)
    by_step = {r["step"]: r for r in usv["rows"]}
    last_usv_step = max(by_step)
    x_b = u_b = None
    rows, extrapolated = [], 0
    for r in uav["rows"]:
        k = r["step"]
        row = {"t": k * config.sample_time, "step": k}
        row.update({key: r[key] for key in UAV_KEYS if key in r})
        b = by_step.get(k)
        if b is not None:
            x_b = np.array([b["usv_x"], b["usv_y"], b["usv_vx"], b["usv_vy"]], dtype=float)
            u_b = np.array([b.get("usv_a_x", 0.0), b.get("usv_a_y", 0.0)], dtype=float)
            row.update({key: b[key] for key in USV_KEYS if key in b})
            row["usv_extrapolated"] = 0
        else:
            if x_b is None:
                raise DmpcError(f"{usv['path']}: no USV row at or before step {k}")
            missing = k - prev_step
            held = u_b if k <= last_usv_step else np.zeros(2)
            for _ in range(missing):
                x_b = boat.step(x_b, held)
            row.update(dict(zip(("usv_x", "usv_y", "usv_vx", "usv_vy"), x_b)))
            row["usv_extrapolated"] = 1
            extrapolated += 1
        prev_step = k
        d = float(np.hypot(row["uav_x"] - row["usv_x"], row["uav_y"] - row["usv_y"]))
        h_min = float(min_height(d, config.safety))
        row.update({"d": d, "h_min": h_min, "margin": row["uav_h"] - h_min,
                    "link_down": int(bool(r.get("link_down", 0) or (b or {}).get("link_down", 0)))})
        rows.append(row)
    counters = {"uav": (uav["footer"] or {}).get("agent", {}),
                "usv": (usv["footer"] or {}).get("agent", {}),
                "uav_to_usv": _link(uav["rows"], usv["rows"]),
                "usv_to_uav": _link(usv["rows"], uav["rows"])}
    wall_s = (uav["footer"] or {}).get("wall_s")
    summary = summarize(config, algorithm, uav["header"]["backend"], rows, counters, wall_s)
    # Deadline: the whole step (wake-up lateness + work) must end within T_s of its start.
    summary["deadline_misses"] = int(sum(r.get("overrun", 0) for r in uav["rows"]))
    summary["deployment"] = {
        "usv_deadline_misses": int(sum(r.get("overrun", 0) for r in usv["rows"])),
        "usv_extrapolated_steps": extrapolated,
        "usv_stop_reason": (usv["footer"] or {}).get("stop_reason", "killed (no footer)"),
        "uav_stop_reason": (uav["footer"] or {}).get("stop_reason", "killed (no footer)"),
        "guard_steps": int(sum(r.get("guard", 0) for r in uav["rows"])),
        "links": {"uav_to_usv": counters["uav_to_usv"], "usv_to_uav": counters["usv_to_uav"]},
        **{f"{role}_{key}": (log["footer"] or {}).get(key)
           for role, log in (("uav", uav), ("usv", usv))
           for key in ("latency_ms", "age_at_use_ms", "decoder", "skipped_steps",
                       "message_bytes")},
        "logs": [uav["path"], usv["path"]],
    }
    return config, rows, summary
