"""Perception: fiducial markers and the dock pose (the only OpenCV user besides tests).

* :mod:`~amrdock.perception.detector`: the :class:`MarkerDetector` Protocol and
  the registry of named detectors (``opencv_edge`` is the default:
  OpenCV's ``ArucoDetector`` plus edge-line corner refinement).
* :mod:`~amrdock.perception.pose`: IPPE with both solutions, joint 6-DOF and
  planar (floor-constrained) fits of marker rigs.
* :mod:`~amrdock.perception.tracking`: ROI-first search.
* :mod:`~amrdock.perception.dock_pose`: flip-resolving hypotheses, gating,
  Kalman filter, timeout.
* :mod:`~amrdock.perception.docks`: the Nav2-format dock database.
* :mod:`~amrdock.perception.pipeline` / :mod:`~amrdock.perception.node`:
  image in, ``ArucoMarkers`` / ``PoseArray`` / ``dock_poses`` out; the
  ros2_aruco baseline.
"""

from __future__ import annotations

from amrdock.perception.camera import PinholeCamera
from amrdock.perception.detector import (
    BUILTIN_DETECTORS,
    Detection,
    DetectorRegistry,
    MarkerDetector,
    Roi,
    make_detector,
    to_gray,
)
from amrdock.perception.dock_pose import (
    DockPoseEstimate,
    DockPoseEstimator,
    DockPoseParams,
    FilterKind,
    Measurement,
)
from amrdock.perception.docks import (
    DockDatabase,
    DockInstance,
    DockMarker,
    DockTypeEntry,
    dock_database_from_scenario,
    dock_database_yaml,
    load_dock_database,
)
from amrdock.perception.errors import DetectorError, PerceptionError, RegistryError
from amrdock.perception.markers import aruco_dictionary, marker_texture
from amrdock.perception.node import DockPerceptionNode, NodeOutput
from amrdock.perception.pipeline import (
    DockPerception,
    FrameResult,
    MarkerDockPipeline,
    PipelineParams,
    Ros2ArucoBaseline,
)
from amrdock.perception.pose import (
    PlanarSolution,
    PoseCandidate,
    Rig,
    RigMarker,
    RigSolution,
    ippe_square,
    marker_object_points,
    pnp_iterative,
    solve_rig,
    solve_rig_planar,
)
from amrdock.perception.refine import refine_corners_edges
from amrdock.perception.tracking import RoiTracker, TrackResult

__all__ = [
    "BUILTIN_DETECTORS",
    "Detection",
    "DetectorError",
    "DetectorRegistry",
    "DockDatabase",
    "DockInstance",
    "DockMarker",
    "DockPerception",
    "DockPerceptionNode",
    "DockPoseEstimate",
    "DockPoseEstimator",
    "DockPoseParams",
    "DockTypeEntry",
    "FilterKind",
    "FrameResult",
    "MarkerDetector",
    "MarkerDockPipeline",
    "Measurement",
    "NodeOutput",
    "PerceptionError",
    "PinholeCamera",
    "PipelineParams",
    "PlanarSolution",
    "PoseCandidate",
    "RegistryError",
    "Rig",
    "RigMarker",
    "RigSolution",
    "Roi",
    "RoiTracker",
    "Ros2ArucoBaseline",
    "TrackResult",
    "aruco_dictionary",
    "dock_database_from_scenario",
    "dock_database_yaml",
    "ippe_square",
    "load_dock_database",
    "make_detector",
    "marker_object_points",
    "marker_texture",
    "pnp_iterative",
    "refine_corners_edges",
    "solve_rig",
    "solve_rig_planar",
    "to_gray",
]
