"""The channels of a landing, for an MCAP file or a live server: one publisher for both.

Timestamps are simulation time, t = k·T_s from the epoch (log time = the messages' own
stamps), so the same run always gives the same messages.

Per row of the time series (steps + 1 rows: the last holds the final state only):

=================  =========================  ==========================================
topic              schema                     messages
=================  =========================  ==========================================
/tf                foxglove.FrameTransforms   steps + 1 (world→uav, world→usv, usv→pad)
/scene             foxglove.SceneUpdate       1 (vehicles, pad disc, danger region)
/plan/uav, /usv    foxglove.SceneUpdate       steps (the plan in force, as a line)
/landing           dmpc.Landing (JSON)        steps + 1
/uav/state         dmpc.UAVState              steps + 1
/usv/state         dmpc.USVState              steps + 1
/uav/command       dmpc.UAVCommand            steps
/usv/command       dmpc.USVCommand            steps
/timing            dmpc.Timing                steps
/status            dmpc.Status                steps + 1 (guard: steps, when configured)
/disturbance       dmpc.Disturbance           steps (only with estimation.disturbance: on)
/deploy/uav, /usv  dmpc.DeployStep            one per logged step of that agent
=================  =========================  ==========================================

A JSON channel gets a message for a row when the row has a value for at least one of its
fields; fields without a value are left out of that message.
"""

from __future__ import annotations

import json

from foxglove import Channel, Context, Schema
from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel

from ..config import Config
from ..record import frames
from ..roles import Role
from . import scene

NUMERIC = {
    "/landing": ("dmpc.Landing", {"h_above_pad": "uav_h", "d": "d", "h_min": "h_min",
                                  "margin": "margin"}),
    "/uav/state": ("dmpc.UAVState", {k: f"uav_{k}" for k in ("x", "y", "h", "vx", "vy", "w")}),
    "/usv/state": ("dmpc.USVState", {k: f"usv_{k}" for k in ("x", "y", "vx", "vy")}),
    "/uav/command": ("dmpc.UAVCommand", {k: k for k in ("a_x", "a_y", "w_cmd", "roll", "pitch")}),
    "/usv/command": ("dmpc.USVCommand", {"a_x": "usv_a_x", "a_y": "usv_a_y"}),
    "/timing": ("dmpc.Timing", {"uav_ms": "uav_ms", "usv_ms": "usv_ms"}),
    "/status": ("dmpc.Status", {"link_down": "link_down", "guard": "guard"}),
}
"""topic: (schema name, {message field: time-series column})."""
DISTURBANCE = {"/disturbance": ("dmpc.Disturbance", {
    "uav_x": "uav_dist_x", "uav_y": "uav_dist_y", "uav_z": "uav_dist_z",
    "usv_x": "usv_dist_x", "usv_y": "usv_dist_y"})}
"""The agents' disturbance estimates: a channel only with ``estimation.disturbance: on``."""
DEPLOY_FIELDS = ("latency_ms", "plan_age", "late_ms", "overrun", "rx", "rejected", "tx",
                 "dropped")
"""Fields of /deploy/<role>: the deployed agent's own log row of a step."""
STATIC_REPEAT_STEPS = 20
_OWN_FRAMES = {Role.UAV: ("uav",), Role.USV: ("usv", "pad")}
"""The frames a deployed agent's own log row places (the USV's carries the pad)."""
"""A live server repeats the static scene this often, for clients that join late."""


def step_ns(step: int, sample_time: float) -> int:
    """Log time (ns) of step k: k·T_s of simulation time."""
    return int(round(step * sample_time * 1e9))


def _schema(name: str, fields) -> Schema:
    properties = {f: {"type": "number"} for f in fields}
    data = json.dumps({"title": name, "type": "object", "properties": properties},
                      sort_keys=True).encode()
    return Schema(name=name, encoding="jsonschema", data=data)


def json_message(row: dict, mapping: dict[str, str]) -> bytes | None:
    """The JSON message of ``mapping``'s fields present in ``row`` (None: none is)."""
    values = {f: row[c] for f, c in mapping.items() if row.get(c) is not None and row[c] == row[c]}
    return json.dumps(values, allow_nan=False, separators=(",", ":")).encode() if values else None


class RunChannels:
    """The channels of one run on a foxglove Context (an MCAP writer or a live server)."""

    def __init__(self, context: Context, config: Config, plans: bool = True,
                 deploy: bool = False):
        self.config = config
        self.lever_arm = frames.pad_lever_arm(config)
        self.heading = frames.Heading()
        self.tf = FrameTransformsChannel("/tf", context=context)
        self.scene = SceneUpdateChannel("/scene", context=context)
        self.plans = ({role: SceneUpdateChannel(f"/plan/{role}", context=context)
                       for role in ("uav", "usv")} if plans else {})
        numeric = NUMERIC | (DISTURBANCE if config.estimation.disturbance == "on" else {})
        self.numeric = {topic: (Channel(topic, schema=_schema(name, mapping),
                                        message_encoding="json", context=context), mapping)
                        for topic, (name, mapping) in numeric.items()}
        schema = _schema("dmpc.DeployStep", DEPLOY_FIELDS)
        self.deploy = ({role: Channel(f"/deploy/{role}", schema=schema, message_encoding="json",
                                      context=context) for role in ("uav", "usv")}
                       if deploy else {})

    def ns(self, step: int) -> int:
        return step_ns(step, self.config.sample_time)

    def publish_static(self, step: int = 0) -> None:
        self.scene.log(scene.static_scene(self.ns(step), self.config.safety),
                       log_time=self.ns(step))

    def publish_row(self, row: dict, plans: dict | None = None) -> None:
        """One time-series row; ``plans``: {role: points (n, 3)} of the plans in force."""
        ns = self.ns(int(row["step"]))
        self._publish(ns, row, scene.row_transforms(ns, row, self.heading(row), self.lever_arm),
                      plans)

    def publish_agent_row(self, role: str, log_row: dict, plan=None) -> None:
        """A deployed agent's own log row (``agent --foxglove``): its frames, the channels
        its fields fill, its plan in force (points (n, 3) or None) and /deploy/<role>."""
        ns = self.ns(int(log_row["step"]))
        own = _OWN_FRAMES[Role(role)]
        transforms = scene.row_transforms(ns, log_row, self.heading(log_row), self.lever_arm, own)
        self._publish(ns, log_row, transforms, None if plan is None else {role: plan})
        self.publish_deploy(role, log_row)

    def _publish(self, ns: int, row: dict, transforms, plans: dict | None) -> None:
        self.tf.log(transforms, log_time=ns)
        for role, points in (plans or {}).items():
            if role in self.plans:
                line = scene.plan_line(ns, role, scene.plan_points(role, points, row))
                self.plans[role].log(line, log_time=ns)
        for channel, mapping in self.numeric.values():
            message = json_message(row, mapping)
            if message is not None:
                channel.log(message, log_time=ns)

    def publish_deploy(self, role: str, log_row: dict) -> None:
        message = json_message(log_row, {f: f for f in DEPLOY_FIELDS})
        if message is not None:
            self.deploy[role].log(message, log_time=self.ns(int(log_row["step"])))


def topics(plans: bool = True, deploy: bool = False, disturbance: bool = False) -> list[str]:
    """Every topic :class:`RunChannels` publishes with these options."""
    names = ["/tf", "/scene"] + (["/plan/uav", "/plan/usv"] if plans else []) + list(NUMERIC)
    names += list(DISTURBANCE) if disturbance else []
    return names + (["/deploy/uav", "/deploy/usv"] if deploy else [])
