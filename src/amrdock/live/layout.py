"""The shipped Foxglove layout (``data/foxglove/amrdock_layout.json``) and how it is made.

Format: the layout file the Foxglove app writes with *Export layout* and reads with
*Import from file* — ``configById`` (one config per panel id ``Type!name``), ``layout`` (the
mosaic tree of panel ids: ``{"first", "second", "direction", "splitPercentage"}``),
``globalVariables``, ``userNodes`` and ``playbackConfig``. Each panel's config is built with
foxglove-sdk's typed layout classes (:mod:`foxglove.layouts`), so its key names are the SDK's,
not guessed; only the envelope (which the SDK writes in a newer form that the app's file
import does not read) is assembled here.

Panels: a 3D view (map, the three scans and the merged scan, the cloud, TF, the plan, the
footprint and protective fields, the dock, the localizer's pose and the robot from
``/robot_description``), following ``base_footprint``; the camera with the detected
markers drawn; the docking phase as state transitions; and the commanded and measured
velocities. The topics are those of a live run and of a ``demo --record`` bag alike.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

import foxglove.layouts as fl

from amrdock.live.overlay import OVERLAY_TOPIC
from amrdock.live.phase import PHASE_TOPIC

__all__ = ["LAYOUT_RESOURCE", "build_layout", "layout_path", "layout_topics", "write_layout"]

LAYOUT_RESOURCE = "data/foxglove/amrdock_layout.json"

SCAN_COLORS = {
    "/lidar_fl/scan": "#f4a261",
    "/lidar_fr/scan": "#e76f51",
    "/lidar_rear/scan": "#e9c46a",
    "/scan": "#d62828",
}
MARKER_TOPICS = ("/markers/footprint", "/markers/plan", "/markers/protective_fields", "/markers/dock")
VELOCITIES = (
    ("/cmd_vel.linear.x", "cmd vx (m/s)", "#1f77b4"),
    ("/cmd_vel.linear.y", "cmd vy (m/s)", "#ff7f0e"),
    ("/cmd_vel.angular.z", "cmd wz (rad/s)", "#2ca02c"),
    ("/odom.twist.twist.linear.x", "odom vx (m/s)", "#9ecae1"),
    ("/odom.twist.twist.linear.y", "odom vy (m/s)", "#fdae6b"),
    ("/odom.twist.twist.angular.z", "odom wz (rad/s)", "#a1d99b"),
)


def _config(
    model: fl.BasePanel | fl.ThreeDeeConfig | fl.ImageConfig | fl.StateTransitionsConfig | fl.PlotConfig,
) -> dict[str, Any]:
    """A foxglove.layouts config as plain JSON data (``None`` fields dropped, as the SDK does)."""
    data: dict[str, Any] = json.loads(model.to_json())
    return data


def _three_d(pose_topic: str) -> dict[str, Any]:
    topics: dict[str, Any] = {
        "/map": fl.BaseRendererRosOccupancyGridTopicSettings(visible=True, color_mode="map", alpha=0.8),
        "/cloud": fl.BaseRendererPointCloudTopicSettings(
            visible=True, point_size=3, color_mode="flat", flat_color="#3a86ff", point_shape="circle"
        ),
        pose_topic: fl.BaseRendererPoseTopicSettings(visible=True, type="arrow", show_covariance=True),
        "/dock_pose": fl.BaseRendererPoseTopicSettings(visible=True, type="axis", axis_scale=0.4),
    }
    for topic, color in SCAN_COLORS.items():
        topics[topic] = fl.BaseRendererLaserScanTopicSettings(
            visible=True,
            point_size=5 if topic == "/scan" else 3,
            color_mode="flat",
            flat_color=color,
            point_shape="circle",
        )
    for topic in MARKER_TOPICS:
        topics[topic] = fl.BaseRendererRosMarkerTopicSettings(visible=True)
    config = fl.ThreeDeeConfig(
        camera_state=fl.ThreeDeeCameraState(
            distance=14.0, perspective=False, phi=0.0, target=(0.0, 0.0, 0.0), theta_offset=90.0
        ),
        follow_mode="follow-position",
        follow_tf="base_footprint",
        scene=fl.BaseRendererSceneSettings(
            transforms=fl.BaseRendererTransforms(show_label=True, label_size=0.08, axis_size=0.3)
        ),
        topics=topics,
        layers={
            "grid": fl.BaseRendererGridLayerSettings(
                visible=True, instance_id="grid", frame_id="map", size=60, divisions=60, color="#24838f40"
            ),
            "urdf": fl.BaseRendererUrdfLayerSettings(
                visible=True,
                instance_id="urdf",
                source_type="topic",
                topic="/robot_description",
                label="amr-v1",
                opacity=0.6,
            ),
        },
    )
    return _config(config)


def build_layout(*, pose_topic: str = "/localization_pose") -> dict[str, Any]:
    """The layout file's content (see the module docstring); ``pose_topic``: the localizer's pose
    (``/localization_pose`` for the scan matcher, ``/amcl_pose`` for AMCL)."""
    image = fl.ImageConfig(image_mode=fl.ImageModeConfig(image_topic=OVERLAY_TOPIC))
    phase = fl.StateTransitionsConfig(
        paths=[
            fl.StateTransitionsSeries(
                value=f"{PHASE_TOPIC}.data", label="docking phase", timestamp_method="receiveTime"
            )
        ],
        is_synced=True,
    )
    plot = fl.PlotConfig(
        paths=[
            fl.PlotSeries(value=v, label=label, color=color, enabled=True, timestamp_method="receiveTime")
            for v, label, color in VELOCITIES
        ],
        show_legend=True,
        legend_display="top",
        x_axis_val="timestamp",
        following_view_width=20.0,
        is_synced=True,
    )
    config_by_id = {
        "3D!amrdock": _three_d(pose_topic),
        "Image!camera": _config(image),
        "StateTransitions!phase": _config(phase),
        "Plot!velocities": _config(plot),
    }
    side = {
        "first": "Image!camera",
        "second": {
            "first": "StateTransitions!phase",
            "second": "Plot!velocities",
            "direction": "column",
            "splitPercentage": 30,
        },
        "direction": "column",
        "splitPercentage": 45,
    }
    return {
        "configById": config_by_id,
        "layout": {"first": "3D!amrdock", "second": side, "direction": "row", "splitPercentage": 60},
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
    }


def layout_topics(layout: dict[str, Any]) -> set[str]:
    """Every topic the layout refers to: 3D topics, the URDF layer's topic, image topics and the
    topics of plot / state-transition paths (``/topic.field`` -> ``/topic``)."""
    out: set[str] = set()
    for pid, cfg in layout["configById"].items():
        out.update(cfg.get("topics", {}))
        out.update(layer["topic"] for layer in cfg.get("layers", {}).values() if "topic" in layer)
        if "imageTopic" in cfg.get("imageMode", {}):
            out.add(cfg["imageMode"]["imageTopic"])
        for path in cfg.get("paths", []) if pid.split("!")[0] in ("Plot", "StateTransitions") else []:
            out.add(path["value"].split(".", 1)[0])
    return out


def layout_path() -> Path:
    """The shipped layout file (inside the installed package)."""
    return Path(str(resources.files("amrdock").joinpath(LAYOUT_RESOURCE)))


def write_layout(path: Path) -> Path:
    """Write :func:`build_layout` to ``path`` (how the shipped file is regenerated)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(build_layout(), indent=2) + "\n", encoding="utf-8")
    return path


if __name__ == "__main__":  # python -m amrdock.live.layout: regenerate the shipped file
    print(write_layout(Path(__file__).resolve().parents[1] / LAYOUT_RESOURCE))
