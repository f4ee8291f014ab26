"""The Foxglove layouts shipped with the package (``layouts/*.json``), built from the topics.

Foxglove's layout file format (Layouts ▸ Import from file): ``configById`` holds each panel's
settings, ``layout`` their split tree. ``landing.json`` is a 3-D view and plots of a run;
``deployed.json`` adds message latency and plan age of a deployed run. The shipped files are
written by ``python -m dmpc_codegen.export.layout`` and a test checks they are up to date.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

LAYOUTS = ("landing", "deployed")
THREE_D = "3D!landing"


def _series(path: str, label: str) -> dict:
    return {"value": path, "enabled": True, "timestampMethod": "receiveTime", "label": label}


def _plot(title: str, *series: tuple[str, str]) -> dict:
    return {"paths": [_series(p, label) for p, label in series], "showLegend": True,
            "legendDisplay": "floating", "showXAxisLabels": True, "showYAxisLabels": True,
            "isSynced": True, "xAxisVal": "timestamp", "foxglovePanelTitle": title}


def three_d_panel() -> dict:
    visible = {"visible": True}
    return {"followTf": "pad", "followMode": "follow-position",
            "cameraState": {"distance": 30.0, "perspective": True, "phi": 55.0,
                            "thetaOffset": 30.0, "target": [0, 0, 0],
                            "targetOffset": [0, 0, 0], "targetOrientation": [0, 0, 0, 1],
                            "fovy": 45.0, "near": 0.5, "far": 5000.0},
            "scene": {"transforms": {"showLabel": True, "axisScale": 0.5}},
            "topics": {"/scene": visible, "/plan/uav": visible, "/plan/usv": visible},
            "layers": {"grid": {"layerId": "foxglove.Grid", "instanceId": "grid",
                                "visible": True, "frameLocked": True, "frameId": "world",
                                "size": 40, "divisions": 40, "lineWidth": 1,
                                "color": "#248eff80", "position": [0, 0, 0],
                                "rotation": [0, 0, 0]}},
            "foxglovePanelTitle": "UAV, USV, pad and danger region"}


def plots(deployed: bool) -> dict[str, dict]:
    panels = {
        "Plot!altitude": _plot("Height above the pad and safety bound",
                               ("/landing.h_above_pad", "h above pad (m)"),
                               ("/landing.h_min", "h_min(d) (m)"),
                               ("/landing.d", "horizontal distance d (m)")),
        "Plot!margin": _plot("Safety margin (negative: inside the danger region)",
                             ("/landing.margin", "margin (m)"),
                             ("/status.link_down", "link down"), ("/status.guard", "guard")),
        "Plot!commands": _plot("Commands",
                               ("/uav/command.a_x", "UAV a_x"), ("/uav/command.a_y", "UAV a_y"),
                               ("/uav/command.w_cmd", "UAV w_cmd"),
                               ("/usv/command.a_x", "USV a_x"), ("/usv/command.a_y", "USV a_y")),
        "Plot!timing": _plot("Solve times (ms)", ("/timing.uav_ms", "UAV"),
                             ("/timing.usv_ms", "USV")),
    }
    if deployed:
        panels["Plot!deploy"] = _plot("Message latency (ms) and plan age (steps)",
                                      ("/deploy/uav.latency_ms", "UAV latency"),
                                      ("/deploy/usv.latency_ms", "USV latency"),
                                      ("/deploy/uav.plan_age", "UAV plan age"),
                                      ("/deploy/usv.plan_age", "USV plan age"))
    return panels


def _column(ids: list[str]):
    """A vertical split tree of equal panels."""
    if len(ids) == 1:
        return ids[0]
    return {"direction": "column", "first": ids[0], "second": _column(ids[1:]),
            "splitPercentage": 100 / len(ids)}


def build_layout(name: str) -> dict:
    panels = plots(deployed=name == "deployed")
    return {"configById": {THREE_D: three_d_panel(), **panels},
            "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1.0},
            "layout": {"direction": "row", "first": THREE_D, "second": _column(list(panels)),
                       "splitPercentage": 55}}


def layout_text(name: str) -> str:
    return json.dumps(build_layout(name), indent=2) + "\n"


def shipped_layout(name: str) -> Path:
    """Path of a layout file shipped as package data."""
    return Path(str(resources.files("dmpc_codegen.export") / "layouts" / f"{name}.json"))


def referenced_topics(layout: dict) -> set[str]:
    """Topics a layout reads: the 3-D panel's and each plot series' (``/topic.field``)."""
    found = set()
    for panel in layout["configById"].values():
        found.update(panel.get("topics", {}))
        found.update(s["value"].split(".", 1)[0] for s in panel.get("paths", []))
    return found


if __name__ == "__main__":
    for layout in LAYOUTS:
        shipped_layout(layout).write_text(layout_text(layout))
        print(shipped_layout(layout))
