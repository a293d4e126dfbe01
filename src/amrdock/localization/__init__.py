"""Localization (pure numpy/scipy): odometry EKF, AMCL and a Gauss-Newton scan matcher.

* :class:`OdomEkf` (robot_localization style) fuses wheel-odometry twist and
  IMU yaw rate into ``odom -> base_footprint``.
* :class:`Amcl` (nav2_amcl behaviour) and :class:`ScanMatcher`
  (neo_localization2 behaviour) implement the :class:`Localizer` protocol:
  observations + odometry in, :class:`PoseEstimate` (``amcl_pose`` and
  ``map -> odom``) out. :data:`LOCALIZERS` names them for configuration.
* :mod:`.params` holds their parameters (thesis names and values),
  :mod:`.carmen` reads CARMEN logs.

No I/O except :mod:`.carmen`'s readers, no wall clock, randomness only through
``np.random.Generator`` arguments.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from amrdock.localization.amcl import Amcl
from amrdock.localization.ekf import OdomEkf
from amrdock.localization.errors import CarmenError, LocalizationError
from amrdock.localization.interfaces import (
    ConstraintMode,
    Localizer,
    LocalizerFactory,
    PoseEstimate,
    Registry,
    pose_message,
    transform_message,
)
from amrdock.localization.observation import (
    BeamSet,
    Observation,
    beams_from_cloud,
    beams_from_points,
    beams_from_scan,
    observation_from_lidars,
)
from amrdock.localization.params import (
    AmclParams,
    EkfParams,
    NeoLocalizationParams,
    load_localization_params,
)
from amrdock.localization.scan_matcher import ScanMatcher
from amrdock.maps.grid import OccupancyGrid

__all__ = [
    "LOCALIZERS",
    "Amcl",
    "AmclParams",
    "BeamSet",
    "CarmenError",
    "ConstraintMode",
    "EkfParams",
    "LocalizationError",
    "Localizer",
    "LocalizerFactory",
    "NeoLocalizationParams",
    "Observation",
    "OdomEkf",
    "PoseEstimate",
    "Registry",
    "ScanMatcher",
    "beams_from_cloud",
    "beams_from_points",
    "beams_from_scan",
    "default_registry",
    "load_localization_params",
    "observation_from_lidars",
    "pose_message",
    "transform_message",
]


def _amcl(grid: OccupancyGrid, params: object, rng: np.random.Generator) -> Localizer:
    if params is None:
        params = AmclParams()
    if not isinstance(params, AmclParams):
        raise LocalizationError(f"amcl: expected AmclParams, got {type(params).__name__}")
    return Amcl(grid, params, rng)


def _scan_matcher(grid: OccupancyGrid, params: object, rng: np.random.Generator) -> Localizer:
    if params is None:
        params = NeoLocalizationParams()
    if not isinstance(params, NeoLocalizationParams):
        raise LocalizationError(f"scan_matcher: expected NeoLocalizationParams, got {type(params).__name__}")
    return ScanMatcher(grid, params, rng)


def default_registry() -> Registry:
    """A fresh registry with the built-in localizers (extend it to add your own)."""
    reg = Registry()
    reg.register("amcl", _amcl)
    reg.register("scan_matcher", _scan_matcher)
    return reg


# name -> factory(grid, params, rng); read-only (params: the node's dataclass or None)
LOCALIZERS: MappingProxyType[str, LocalizerFactory] = MappingProxyType(
    {"amcl": _amcl, "scan_matcher": _scan_matcher}
)
