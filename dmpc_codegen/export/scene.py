"""The 3-D scene as Foxglove messages: frame transforms, the vehicles, the pad, the danger
region of Fig. 2 around the pad and each agent's predicted plan as a line."""

from __future__ import annotations

import math

import numpy as np
from foxglove.messages import (Color, CubePrimitive, CylinderPrimitive, FrameTransform,
                               FrameTransforms, LinePrimitive, LinePrimitiveLineType, Point3,
                               Pose, Quaternion, SceneEntity, SceneUpdate, TextPrimitive,
                               Timestamp, TriangleListPrimitive, Vector3)

from ..config import SafetyParams
from ..record import frames
from ..roles import Role

SEGMENTS = 48
"""Facets of the round shapes (pad disc edges, danger region)."""
DANGER_OUTER_EXTRA_M = 3.0
"""The danger region continues at h < h_s for every d ≥ d_s; it is drawn out to d_s + this."""
RED, GREEN, BLUE, GREY = (0.85, 0.1, 0.1), (0.1, 0.7, 0.2), (0.1, 0.35, 0.9), (0.55, 0.55, 0.6)
ROLE_COLORS = {"uav": BLUE, "usv": GREEN}


def stamp(ns: int) -> Timestamp:
    return Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)


def color(rgb, a: float = 1.0) -> Color:
    return Color(r=rgb[0], g=rgb[1], b=rgb[2], a=a)


def pose(position=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0, 1.0)) -> Pose:
    return Pose(position=Vector3(x=position[0], y=position[1], z=position[2]),
                orientation=Quaternion(x=rotation[0], y=rotation[1], z=rotation[2], w=rotation[3]))


def transform(ns: int, parent: str, child: str, p: frames.Pose) -> FrameTransform:
    t, q = p.translation, p.rotation
    return FrameTransform(timestamp=stamp(ns), parent_frame_id=parent, child_frame_id=child,
                          translation=Vector3(x=t[0], y=t[1], z=t[2]),
                          rotation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))


def row_transforms(ns: int, row: dict, heading: float, lever_arm,
                   children=("uav", "usv", "pad")) -> FrameTransforms:
    """world → uav, world → usv, usv → pad at one row (those of ``children``: a deployed
    agent knows only its own, the UAV's ``uav``, the USV's ``usv`` and ``pad``)."""
    poses = {"uav": ("world", frames.uav_pose(row)),
             "usv": ("world", frames.usv_pose(row, heading)),
             "pad": ("usv", frames.pad_pose(lever_arm))}
    return FrameTransforms(transforms=[transform(ns, parent, child, pose)
                                       for child, (parent, pose) in poses.items()
                                       if child in children])


def _ring(radius: float, z: float) -> list[Point3]:
    angles = np.linspace(0.0, 2 * math.pi, SEGMENTS + 1)
    return [Point3(x=radius * math.cos(a), y=radius * math.sin(a), z=z) for a in angles]


def _band(r0: float, z0: float, r1: float, z1: float) -> list[Point3]:
    """Triangles of the surface of revolution between the circles (r0, z0) and (r1, z1)."""
    inner, outer = _ring(r0, z0), _ring(r1, z1)
    points = []
    for i in range(SEGMENTS):
        points += [inner[i], outer[i], outer[i + 1], inner[i], outer[i + 1], inner[i + 1]]
    return points


def danger_region(ns: int, safety: SafetyParams) -> SceneEntity:
    """The boundary h = h_min(d) of the danger region, in the pad frame: the cone from the
    pad's edge d_l (h = 0) to d_s (h = h_s), then the ceiling h = h_s outside d_s."""
    outer = safety.d_s + DANGER_OUTER_EXTRA_M
    surface = _band(safety.d_l, 0.0, safety.d_s, safety.h_s) + _band(safety.d_s, safety.h_s,
                                                                       outer, safety.h_s)
    edges = [LinePrimitive(type=LinePrimitiveLineType.LineStrip, pose=pose(), thickness=0.03,
                           points=_ring(r, z), color=color(RED))
             for r, z in ((safety.d_l, 0.0), (safety.d_s, safety.h_s), (outer, safety.h_s))]
    return SceneEntity(timestamp=stamp(ns), frame_id="pad", id="danger_region",
                       frame_locked=True, lines=edges,
                       triangles=[TriangleListPrimitive(pose=pose(), points=surface,
                                                        color=color(RED, 0.2))])


def _label(text: str, z: float) -> TextPrimitive:
    return TextPrimitive(pose=pose((0.0, 0.0, z)), billboard=True, font_size=14.0,
                         scale_invariant=True, color=color((1.0, 1.0, 1.0)), text=text)


def static_scene(ns: int, safety: SafetyParams) -> SceneUpdate:
    """Vehicles and pad (locked to their frames) and the danger region: published once."""
    pad = SceneEntity(timestamp=stamp(ns), frame_id="pad", id="pad", frame_locked=True,
                      cylinders=[CylinderPrimitive(
                          pose=pose((0.0, 0.0, -0.02)),
                          size=Vector3(x=2 * safety.d_l, y=2 * safety.d_l, z=0.04),
                          bottom_scale=1.0, top_scale=1.0, color=color(GREEN, 0.8))])
    usv = SceneEntity(timestamp=stamp(ns), frame_id="usv", id="usv", frame_locked=True,
                      cubes=[CubePrimitive(pose=pose((0.0, 0.0, -0.3)),
                                           size=Vector3(x=3.0, y=1.4, z=0.5),
                                           color=color(GREY))],
                      texts=[_label("USV", 0.6)])
    uav = SceneEntity(timestamp=stamp(ns), frame_id="uav", id="uav", frame_locked=True,
                      cubes=[CubePrimitive(pose=pose(), size=Vector3(x=0.6, y=0.6, z=0.12),
                                           color=color(BLUE))],
                      texts=[_label("UAV", 0.5)])
    return SceneUpdate(entities=[usv, pad, uav, danger_region(ns, safety)])


def plan_line(ns: int, role: str, points: np.ndarray) -> SceneUpdate:
    """One agent's plan in force as a line strip in the world frame."""
    line = LinePrimitive(type=LinePrimitiveLineType.LineStrip, pose=pose(), thickness=0.06,
                         points=[Point3(x=float(x), y=float(y), z=float(z)) for x, y, z in points],
                         color=color(ROLE_COLORS[role]))
    return SceneUpdate(entities=[SceneEntity(timestamp=stamp(ns), frame_id="world",
                                             id=f"{role}_plan", lines=[line])])


def plan_points(role: str, points: np.ndarray, row: dict) -> np.ndarray:
    """A plan's points in the world frame at ``row``. Plan heights are heights above the pad
    (the UAV's from its vertical plan, problem (2)); where a plan has none (a recording of
    horizontal plans only) the UAV's is drawn at its current height and the USV's on the
    deck."""
    points = np.array(points, dtype=float)
    missing = frames.value(row, "uav_h") if Role(role).lands else 0.0
    points[np.isnan(points[:, 2]), 2] = missing
    points[:, 2] += frames.pad_height(row)
    return points
