"""The localizer seam: a small Protocol, its result type, and a registry of implementations.

Every localizer estimates the pose of ``base_footprint`` in ``map`` from
observations and the odometry pose (``base_footprint`` in ``odom``, e.g. the
EKF's), and expresses its correction as the transform ``map -> odom``
(REP 105): ``pose_in_map = map_to_odom * odom_pose``.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from amrdock.geometry.se2 import SE2
from amrdock.localization.errors import LocalizationError
from amrdock.localization.observation import Observation
from amrdock.maps.grid import OccupancyGrid
from amrdock.messages import (
    Header,
    PoseWithCovariance,
    PoseWithCovarianceStamped,
    Time,
    TransformStamped,
    pose_from_se2,
    transform_from_se2,
)

__all__ = [
    "ConstraintMode",
    "Localizer",
    "LocalizerFactory",
    "PoseEstimate",
    "Registry",
    "covariance_6x6",
    "pose_message",
    "transform_message",
]

F64 = NDArray[np.float64]


class ConstraintMode(enum.Enum):
    """How many pose directions the last scan constrained (neo_localization2's modes)."""

    NONE = "0D"  # no usable match: odometry only
    ONE_D = "1D"  # one position direction, yaw from odometry
    ONE_D_YAW = "1D+yaw"  # one position direction and yaw
    TWO_D = "2D"  # full pose
    PARTICLES = "particles"  # AMCL: the particle set decides


@dataclass(frozen=True, slots=True)
class PoseEstimate:
    """One localizer output (what ``amcl_pose`` and TF ``map -> odom`` carry).

    Attributes:
        stamp_s: time of the observation (s).
        pose: ``base_footprint`` in ``map`` at ``stamp_s``.
        covariance: ``(3, 3)`` covariance of ``(x_m, y_m, yaw_rad)`` in ``map``.
        map_to_odom: the ``odom`` frame in ``map``.
        odom_pose: ``base_footprint`` in ``odom`` used for this estimate.
        mode: constraint mode of this update.
        info: diagnostics (particle count, score, ...), numbers only.
    """

    stamp_s: float
    pose: SE2
    covariance: F64
    map_to_odom: SE2
    odom_pose: SE2
    mode: ConstraintMode
    info: Mapping[str, float] = field(default_factory=dict)


@runtime_checkable
class Localizer(Protocol):
    """A map-based localizer (AMCL, the scan matcher, ...).

    ``update`` returns a new estimate when the localizer ran a filter update
    for this observation, or ``None`` when it skipped it (AMCL before the robot
    moved ``update_min_d``, the scan matcher between ``loc_update_time``
    periods). Between updates the current pose is ``map_to_odom * odom_pose``.
    """

    name: str
    supports_global_initialization: bool

    @property
    def map_to_odom(self) -> SE2: ...

    @property
    def last_estimate(self) -> PoseEstimate | None: ...

    def set_initial_pose(self, pose: SE2, covariance: F64 | None = None) -> None:
        """Reset to ``pose`` (``base_footprint`` in ``map``) with ``covariance`` ``(3, 3)``
        (``None``: the localizer's default initial spread); used at the next update."""
        ...

    def global_initialize(self) -> None:
        """Forget the pose: the next updates search the whole map (kidnapped robot).

        Raises:
            LocalizationError: if the localizer cannot (``supports_global_initialization`` false).
        """
        ...

    def update(self, observation: Observation, odom_pose: SE2) -> PoseEstimate | None:
        """Fuse one observation taken when ``base_footprint`` was at ``odom_pose`` in ``odom``."""
        ...


LocalizerFactory = Callable[[OccupancyGrid, object, np.random.Generator], Localizer]


class Registry:
    """Named localizer factories ``factory(grid, params, rng) -> Localizer``; refuses duplicates."""

    def __init__(self) -> None:
        self._factories: dict[str, LocalizerFactory] = {}

    def register(self, name: str, factory: LocalizerFactory) -> None:
        if name in self._factories:
            raise LocalizationError(f"localizer {name!r} is already registered")
        self._factories[name] = factory

    def names(self) -> tuple[str, ...]:
        return tuple(self._factories)

    def create(self, name: str, grid: OccupancyGrid, params: object, rng: np.random.Generator) -> Localizer:
        """Build the localizer ``name`` on ``grid`` with its ``params`` and ``rng``."""
        if name not in self._factories:
            known = ", ".join(self._factories)
            raise LocalizationError(f"no localizer {name!r} (known: {known})")
        return self._factories[name](grid, params, rng)

    def __contains__(self, name: object) -> bool:
        return name in self._factories

    def __iter__(self) -> Iterator[str]:
        return iter(self._factories)


def covariance_6x6(cov3: F64) -> F64:
    """Row-major 36-vector over (x, y, z, rot x, rot y, rot z) from a ``(3, 3)`` (x, y, yaw) covariance."""
    c = np.zeros((6, 6))
    idx = (0, 1, 5)
    for i, a in enumerate(idx):
        for j, b in enumerate(idx):
            c[a, b] = cov3[i, j]
    return c.reshape(-1)


def _stamp(t_s: float) -> Time:
    return Time.from_ns(max(0, round(t_s * 1e9)))


def pose_message(est: PoseEstimate, frame_id: str = "map") -> PoseWithCovarianceStamped:
    """``amcl_pose``: the estimate as ``PoseWithCovarianceStamped`` in ``frame_id``."""
    return PoseWithCovarianceStamped(
        Header(_stamp(est.stamp_s), frame_id),
        PoseWithCovariance(pose_from_se2(est.pose), covariance_6x6(est.covariance)),
    )


def transform_message(
    est: PoseEstimate, *, parent: str = "map", child: str = "odom", tolerance_s: float = 0.0
) -> TransformStamped:
    """TF ``map -> odom`` of the estimate, stamped ``stamp_s + tolerance_s``
    (nav2's ``transform_tolerance`` post-dates it)."""
    return TransformStamped(
        Header(_stamp(est.stamp_s + tolerance_s), parent), child, transform_from_se2(est.map_to_odom)
    )


def se2_delta(a: SE2, b: SE2) -> tuple[float, float, float]:
    """Component-wise ``b - a`` (x, y, wrapped yaw): nav2's odometry delta in the odom frame."""
    d = (b.yaw - a.yaw + math.pi) % (2.0 * math.pi) - math.pi
    return (b.x - a.x, b.y - a.y, d)
