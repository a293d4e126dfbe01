"""Path following and protective fields (pure: arrays and value objects in, twists out).

* :class:`PathFollower` seam + :func:`default_registry` with ``neo_thesis``
  (neo_local_planner2's law, thesis ``FollowPath`` values) and ``amrdock``
  (time-optimal profile + feedback for the omni base);
* :func:`time_optimal_bound`: the benchmark's ``bound_s`` along a path;
* :mod:`amrdock.control.docking`: docking controllers (``thesis_p``, ``graceful``,
  ``amrdock``) behind :class:`DockingController`, and :func:`time_optimal_dock_bound`;
* :class:`ProtectiveField`: speed-dependent stop / slow-down zones on the merged scan.

Frames: paths and poses in ``map``; twists and scan points in ``base_footprint``.
"""

from __future__ import annotations

from amrdock.control.amrdock_follower import AmrdockFollower, AmrdockFollowerParams
from amrdock.control.docking import (
    AmrdockDockingController,
    AmrdockDockingParams,
    DockingController,
    DockingFailure,
    DockingOutput,
    DockingRegistry,
    DockingStatus,
    GracefulDockingController,
    GracefulParams,
    ThesisPlanarController,
    ThesisPlanarParams,
    default_docking_registry,
    time_optimal_dock_bound,
)
from amrdock.control.errors import ControlError
from amrdock.control.interfaces import (
    FollowerFactory,
    FollowerOutput,
    FollowerRegistry,
    FollowerSpec,
    FollowerStatus,
    PathFollower,
    Twist2D,
)
from amrdock.control.neo import CostFn, FollowPathParams, NeoThesisFollower
from amrdock.control.profile import AccelConstraint, VelocityProfile, plan_profile, time_optimal_bound
from amrdock.control.safety import (
    FieldKind,
    ProtectiveField,
    ProtectiveFieldParams,
    ProtectiveFieldResult,
    limit_twist,
    points_in_convex_polygon,
    protective_zones,
)

__all__ = [
    "AccelConstraint",
    "AmrdockDockingController",
    "AmrdockDockingParams",
    "AmrdockFollower",
    "AmrdockFollowerParams",
    "ControlError",
    "CostFn",
    "DockingController",
    "DockingFailure",
    "DockingOutput",
    "DockingRegistry",
    "DockingStatus",
    "FieldKind",
    "FollowPathParams",
    "FollowerFactory",
    "FollowerOutput",
    "FollowerRegistry",
    "FollowerSpec",
    "FollowerStatus",
    "GracefulDockingController",
    "GracefulParams",
    "NeoThesisFollower",
    "PathFollower",
    "ProtectiveField",
    "ProtectiveFieldParams",
    "ProtectiveFieldResult",
    "ThesisPlanarController",
    "ThesisPlanarParams",
    "Twist2D",
    "VelocityProfile",
    "default_docking_registry",
    "default_registry",
    "limit_twist",
    "plan_profile",
    "points_in_convex_polygon",
    "protective_zones",
    "time_optimal_bound",
    "time_optimal_dock_bound",
]


def _neo(params: object) -> PathFollower:
    assert isinstance(params, FollowPathParams)
    return NeoThesisFollower(params)


def _amrdock(params: object) -> PathFollower:
    assert isinstance(params, AmrdockFollowerParams)
    return AmrdockFollower(params)


def default_registry() -> FollowerRegistry:
    """A fresh registry with the built-in followers ``neo_thesis`` and ``amrdock`` (extend it freely)."""
    reg = FollowerRegistry()
    reg.register("neo_thesis", FollowPathParams, _neo)
    reg.register("amrdock", AmrdockFollowerParams, _amrdock)
    return reg
