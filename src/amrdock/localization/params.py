"""Typed parameters of the localization nodes, with the thesis's names and values.

Three ROS 2 nodes, one frozen dataclass each, loadable from one parameter file
with :func:`load_localization_params` (``amrdock.config.load_ros_params``):

* ``amcl`` -> :class:`AmclParams`: nav2_amcl names; defaults are the values of
  thesis section 4.3.2 (alpha1..5 = 0.2, 500..2000 particles, 60 beams, ...).
* ``neo_localization2_node`` -> :class:`NeoLocalizationParams`:
  neo_localization2 names; defaults from thesis section 4.3.5.
* ``ekf_filter_node`` -> :class:`EkfParams`: robot_localization names for a
  planar (``two_d_mode``) filter that fuses twist only.

Units follow the original packages: metres, radians, seconds, except
``loc_update_time`` (milliseconds, as in the thesis) and ``map_update_rate``
(1/s).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from amrdock.config import load_ros_params, rule

__all__ = [
    "NODE_SCHEMA",
    "TUNED_AMCL_ALPHAS",
    "TUNED_AMCL_OVERRIDES",
    "TUNED_AMCL_SENSOR_MODEL",
    "AmclParams",
    "EkfParams",
    "InitialPose",
    "LaserModelType",
    "NeoLocalizationParams",
    "RobotModelType",
    "load_localization_params",
    "tuned_amcl_params",
]

# robot_localization's 15-element state order.
STATE_15 = (
    "x",
    "y",
    "z",
    "roll",
    "pitch",
    "yaw",
    "vx",
    "vy",
    "vz",
    "vroll",
    "vpitch",
    "vyaw",
    "ax",
    "ay",
    "az",
)
_TWIST_INDICES = (6, 7, 11)  # vx, vy, vyaw: the planar twist this EKF fuses


class LaserModelType(enum.Enum):
    """nav2_amcl ``laser_model_type`` values implemented here (``beam`` is not)."""

    LIKELIHOOD_FIELD = "likelihood_field"
    LIKELIHOOD_FIELD_PROB = "likelihood_field_prob"


class RobotModelType(enum.Enum):
    """nav2_amcl ``robot_model_type`` plugin names."""

    OMNI = "nav2_amcl::OmniMotionModel"
    DIFFERENTIAL = "nav2_amcl::DifferentialMotionModel"


@dataclass(frozen=True, slots=True, kw_only=True)
class InitialPose:
    """``initial_pose`` of nav2_amcl / neo_localization2: pose in ``map`` (m, rad)."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    yaw: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class AmclParams:
    """``amcl: ros__parameters`` (nav2_amcl names, thesis 4.3.2 values).

    Only ``z_hit`` and ``z_rand`` enter the likelihood-field models; ``z_max``,
    ``z_short`` and ``lambda_short`` belong to nav2's beam model and are
    accepted for compatibility (the thesis's values sum to 1.1, which nav2 does
    not check either). ``pf_z`` is the probability of the KLD bound and is
    converted to its standard normal quantile (0.99 -> 2.326) as Fox (2003)
    intends; nav2 uses the number itself as the quantile. ``laser_min_range``
    and ``laser_max_range`` <= 0 mean "use the scan's own limits".

    ``field_interpolation`` (amrdock extension, default off = nav2): look the
    likelihood field up as a bilinearly interpolated distance to the occupied
    cells' boundary instead of nav2's cell-centre to cell-centre distance,
    which is quantized to the map resolution.
    """

    alpha1: float = field(default=0.2, metadata=rule(ge=0.0))
    alpha2: float = field(default=0.2, metadata=rule(ge=0.0))
    alpha3: float = field(default=0.2, metadata=rule(ge=0.0))
    alpha4: float = field(default=0.2, metadata=rule(ge=0.0))
    alpha5: float = field(default=0.2, metadata=rule(ge=0.0))
    base_frame_id: str = "base_footprint"
    beam_skip_distance: float = field(default=0.5, metadata=rule(gt=0.0))
    beam_skip_error_threshold: float = field(default=0.9, metadata=rule(ge=0.0, le=1.0))
    beam_skip_threshold: float = field(default=0.3, metadata=rule(ge=0.0, le=1.0))
    do_beamskip: bool = False
    global_frame_id: str = "map"
    lambda_short: float = field(default=0.1, metadata=rule(gt=0.0))
    laser_likelihood_max_dist: float = field(default=2.0, metadata=rule(gt=0.0))
    laser_max_range: float = 20.0
    laser_min_range: float = 0.75
    laser_model_type: LaserModelType = LaserModelType.LIKELIHOOD_FIELD
    max_beams: int = field(default=60, metadata=rule(ge=2))
    max_particles: int = field(default=2000, metadata=rule(ge=1))
    min_particles: int = field(default=500, metadata=rule(ge=1))
    odom_frame_id: str = "odom"
    pf_err: float = field(default=0.05, metadata=rule(gt=0.0, lt=1.0))
    pf_z: float = field(default=0.99, metadata=rule(gt=0.5, lt=1.0))
    recovery_alpha_fast: float = field(default=0.0, metadata=rule(ge=0.0, le=1.0))
    recovery_alpha_slow: float = field(default=0.0, metadata=rule(ge=0.0, le=1.0))
    resample_interval: int = field(default=1, metadata=rule(ge=1))
    robot_model_type: RobotModelType = RobotModelType.OMNI
    save_pose_rate: float = field(default=0.5, metadata=rule(ge=0.0))
    sigma_hit: float = field(default=0.2, metadata=rule(gt=0.0))
    tf_broadcast: bool = True
    transform_tolerance: float = field(default=1.0, metadata=rule(ge=0.0))
    update_min_a: float = field(default=0.2, metadata=rule(ge=0.0))
    update_min_d: float = field(default=0.25, metadata=rule(ge=0.0))
    z_hit: float = field(default=0.5, metadata=rule(ge=0.0, le=1.0))
    z_max: float = field(default=0.05, metadata=rule(ge=0.0, le=1.0))
    z_rand: float = field(default=0.5, metadata=rule(ge=0.0, le=1.0))
    z_short: float = field(default=0.05, metadata=rule(ge=0.0, le=1.0))
    scan_topic: str = "scan"
    pointcloud_topic: str = "cloud"
    set_initial_pose: bool = True
    initial_pose: InitialPose = field(default_factory=InitialPose)
    field_interpolation: bool = False
    initial_cov_xx: float = field(default=0.25, metadata=rule(ge=0.0))
    initial_cov_yy: float = field(default=0.25, metadata=rule(ge=0.0))
    initial_cov_aa: float = field(default=(math.pi / 12.0) ** 2, metadata=rule(ge=0.0))

    def __post_init__(self) -> None:
        if self.min_particles > self.max_particles:
            raise ValueError("min_particles: must be <= max_particles")
        if (
            self.laser_min_range > 0
            and self.laser_max_range > 0
            and self.laser_min_range >= self.laser_max_range
        ):
            raise ValueError("laser_min_range: must be < laser_max_range")
        if self.z_hit + self.z_rand <= 0.0:
            raise ValueError("z_hit: z_hit + z_rand must be > 0")


@dataclass(frozen=True, slots=True, kw_only=True)
class NeoLocalizationParams:
    """``neo_localization2_node: ros__parameters`` (neo_localization2 names, thesis 4.3.5 values).

    Extensions of amrdock (not in neo_localization2), all with defaults that
    need no tuning:

    * ``max_points``: points used per update (evenly subsampled, with weights
      so that the solver's sums keep the scale of the full scan); 0 = all.
    * ``correlation_length_m``: size of the surface patches whose points share
      an error (map quantization, unmapped objects) in the covariance of a
      scan match;
      ``range_std_m``: white per-point range noise, added to that covariance
      (see :mod:`amrdock.localization.scan_matcher`).
    * ``decorrelation_length_m``: distance driven over which successive scan
      matches' errors decorrelate (``rho = exp(-d / decorrelation_length_m)``;
      standing still they are fully correlated whatever its value).
    * ``weak_constraints`` (opt-in, default false = neo): in the 1D modes,
      also update the weakly constrained position direction with a gated
      Kalman gain when at least two surfaces facing it agree (see
      :meth:`amrdock.localization.scan_matcher.ScanMatcher._weak_update` for
      what it gains and the unmapped-object cases that can still fool it).
    """

    base_frame: str = "base_footprint"
    odom_frame: str = "odom"
    map_frame: str = "map"
    update_gain: float = field(default=0.5, metadata=rule(gt=0.0, le=1.0))
    confidence_gain: float = field(default=0.01, metadata=rule(ge=0.0, lt=1.0))
    sample_rate: int = field(default=10, metadata=rule(ge=0))
    loc_update_time: int = field(default=100, metadata=rule(ge=1))
    loc_update_rate: int | None = field(default=None, metadata=rule(ge=1))
    map_update_rate: float = field(default=0.5, metadata=rule(gt=0.0))
    map_size: int = field(default=1000, metadata=rule(ge=16))
    map_downscale: int = field(default=0, metadata=rule(ge=0, le=4))
    num_smooth: int = field(default=5, metadata=rule(ge=0, le=50))
    min_score: float = field(default=0.2, metadata=rule(ge=0.0))
    odometry_std_xy: float = field(default=0.01, metadata=rule(ge=0.0))
    odometry_std_yaw: float = field(default=0.01, metadata=rule(ge=0.0))
    min_sample_std_xy: float = field(default=0.025, metadata=rule(ge=0.0))
    min_sample_std_yaw: float = field(default=0.025, metadata=rule(ge=0.0))
    max_sample_std_xy: float = field(default=0.5, metadata=rule(ge=0.0))
    max_sample_std_yaw: float = field(default=0.5, metadata=rule(ge=0.0))
    constrain_threshold: float = field(default=0.1, metadata=rule(ge=0.0))
    constrain_threshold_yaw: float = field(default=0.2, metadata=rule(ge=0.0))
    min_points: int = field(default=20, metadata=rule(ge=1))
    solver_gain: float = field(default=0.1, metadata=rule(gt=0.0, le=1.0))
    solver_damping: float = field(default=1000.0, metadata=rule(ge=0.0))
    solver_iterations: int = field(default=20, metadata=rule(ge=1))
    transform_timeout: float = field(default=0.2, metadata=rule(ge=0.0))
    broadcast_tf: bool = True
    scan_topic: str = "scan"
    initialpose: str = "initialpose"
    map_tile: str = "map_tile"
    map_pose: str = "map_pose"
    particle_cloud: str = "cloud"
    amcl_pose: str = "amcl_pose"
    set_initial_pose: bool = True
    initial_pose: InitialPose = field(default_factory=InitialPose)
    max_points: int = field(default=300, metadata=rule(ge=0))
    range_std_m: float = field(default=0.01, metadata=rule(ge=0.0))
    correlation_length_m: float = field(default=1.0, metadata=rule(gt=0.0))
    weak_constraints: bool = False
    decorrelation_length_m: float = field(default=0.3, metadata=rule(gt=0.0))
    # amrdock: a correlative search seeds the solver after an initial pose and while no scan
    # matched (mode 0D), over 3 sigma of the covariance capped at these windows (m, rad)
    correlative_search: bool = True
    search_window_xy_m: float = field(default=0.35, metadata=rule(gt=0.0, le=2.0))
    search_window_yaw_rad: float = field(default=0.2, metadata=rule(gt=0.0, le=1.0))
    # amrdock: also search before every update, over at least 3x the seed spread
    # (min_sample_std_*): the basin for odometry read seldom (every 1 m / 30 deg)
    search_every_update: bool = False

    def __post_init__(self) -> None:
        if self.min_sample_std_xy > self.max_sample_std_xy:
            raise ValueError("min_sample_std_xy: must be <= max_sample_std_xy")
        if self.min_sample_std_yaw > self.max_sample_std_yaw:
            raise ValueError("min_sample_std_yaw: must be <= max_sample_std_yaw")
        if 0 < self.max_points < self.min_points:
            raise ValueError("max_points: must be 0 (all) or >= min_points")

    @property
    def update_period_s(self) -> float:
        """Localization update period (s) from ``loc_update_rate`` or ``loc_update_time`` (ms)."""
        ms = self.loc_update_rate if self.loc_update_rate is not None else self.loc_update_time
        return ms * 1e-3


def _twist_config(*on: int) -> tuple[bool, ...]:
    return tuple(i in on for i in range(15))


@dataclass(frozen=True, slots=True, kw_only=True)
class EkfParams:
    """``ekf_filter_node: ros__parameters`` (robot_localization names), planar twist fusion.

    ``odom0_config`` / ``imu0_config`` are robot_localization's 15 booleans in
    the order x y z roll pitch yaw vx vy vz vroll vpitch vyaw ax ay az; only the
    planar twist entries (vx, vy, vyaw) may be true here. The covariances are
    given as their 15 diagonal entries (robot_localization's defaults; off-
    diagonal entries are not supported). ``*_twist_rejection_threshold`` is
    the Mahalanobis distance (in sigmas) above which a measurement is
    rejected.

    amrdock extensions (not in robot_localization):

    * ``odom0_twist_period_s``: the wheel odometry reports the *mean* twist
      of its last period (increment / period); the measurement is applied at
      the period's middle (stamp - period / 2) instead of at the stamp, which
      removes a lag of about one period times the speed (2 cm at 1 m/s and
      50 Hz). 0 = robot_localization behaviour.
    * ``imu0_gyro_bias_estimation``: a gyro bias state (random walk of
      ``imu0_gyro_bias_walk`` rad/s/sqrt(s), prior std ``imu0_gyro_bias_std``
      rad/s) observed through the difference of the IMU and wheel yaw rates.
    """

    frequency: float = field(default=50.0, metadata=rule(gt=0.0))
    sensor_timeout: float = field(default=0.1, metadata=rule(gt=0.0))
    two_d_mode: bool = True
    publish_tf: bool = True
    map_frame: str = "map"
    odom_frame: str = "odom"
    base_link_frame: str = "base_footprint"
    world_frame: str = "odom"
    odom0: str = "/wheel/odom"
    odom0_config: tuple[bool, ...] = field(default=_twist_config(6, 7, 11), metadata=rule(length=15))
    odom0_twist_rejection_threshold: float = field(default=5.0, metadata=rule(gt=0.0))
    imu0: str = "/imu/data"
    imu0_config: tuple[bool, ...] = field(default=_twist_config(11), metadata=rule(length=15))
    imu0_twist_rejection_threshold: float = field(default=5.0, metadata=rule(gt=0.0))
    process_noise_covariance: tuple[float, ...] = field(
        default=(0.05, 0.05, 0.06, 0.03, 0.03, 0.06, 0.025, 0.025, 0.04, 0.01, 0.01, 0.02, 0.01, 0.01, 0.015),
        metadata=rule(length=15, ge=0.0),
    )
    initial_estimate_covariance: tuple[float, ...] = field(
        default=(1e-9,) * 15, metadata=rule(length=15, ge=0.0)
    )
    odom0_twist_period_s: float = field(default=0.02, metadata=rule(ge=0.0, le=1.0))
    imu0_gyro_bias_estimation: bool = True
    imu0_gyro_bias_std: float = field(default=0.005, metadata=rule(gt=0.0))
    imu0_gyro_bias_walk: float = field(default=1e-4, metadata=rule(ge=0.0))

    def __post_init__(self) -> None:
        if not self.two_d_mode:
            raise ValueError("two_d_mode: only the planar filter (two_d_mode: true) is implemented")
        if self.world_frame != self.odom_frame:
            raise ValueError("world_frame: must equal odom_frame (this EKF publishes odom -> base)")
        for name in ("odom0_config", "imu0_config"):
            cfg = getattr(self, name)
            bad = [STATE_15[i] for i, v in enumerate(cfg) if v and i not in _TWIST_INDICES]
            if bad:
                raise ValueError(f"{name}: only vx, vy, vyaw can be fused (got {', '.join(bad)})")

    def fused(self, sensor: str) -> tuple[int, ...]:
        """Indices into the planar twist ``(vx, vy, vyaw)`` fused from ``odom0`` or ``imu0``."""
        cfg = self.odom0_config if sensor == "odom0" else self.imu0_config
        return tuple(k for k, i in enumerate(_TWIST_INDICES) if cfg[i])


# amrdock's AMCL settings for amr-v1 (everything else as in the thesis):
#  * alpha1..5 = 2e-4: nav2 uses them as variances per squared motion, so the odometry
#    error allowed per update is sqrt(2e-4) = 1.4 % of the motion (3.5 mm per 0.25 m); the
#    EKF's actual error is about 0.6 % (the thesis's 0.2 allows 45 %, 11 cm per update);
#  * likelihood_field_prob (product of beam likelihoods) with sigma_hit = 0.05 m, the map
#    resolution, z_hit 0.9 / z_rand 0.1 (the thesis's 1 + sum pz^3 weighting changes a
#    particle's weight by only ~8 % for a 5 cm offset);
#  * field_interpolation: sub-cell distances instead of nav2's cell-centre ones.
TUNED_AMCL_ALPHAS: dict[str, Any] = {f"alpha{i}": 2e-4 for i in range(1, 6)}
TUNED_AMCL_SENSOR_MODEL: dict[str, Any] = {
    "laser_model_type": LaserModelType.LIKELIHOOD_FIELD_PROB,
    "sigma_hit": 0.05,
    "z_hit": 0.9,
    "z_rand": 0.1,
    "field_interpolation": True,
}
TUNED_AMCL_OVERRIDES: dict[str, Any] = TUNED_AMCL_ALPHAS | TUNED_AMCL_SENSOR_MODEL


def tuned_amcl_params(base: AmclParams | None = None) -> AmclParams:
    """``base`` (default: the thesis's values) with :data:`TUNED_AMCL_OVERRIDES` applied."""
    return replace(base or AmclParams(), **TUNED_AMCL_OVERRIDES)


NODE_SCHEMA: dict[str, type[Any]] = {
    "amcl": AmclParams,
    "neo_localization2_node": NeoLocalizationParams,
    "ekf_filter_node": EkfParams,
}


def load_localization_params(path: str | Path | None, *, allow_unknown_nodes: bool = True) -> dict[str, Any]:
    """Load the three localization nodes from a ROS 2 parameter file (defaults when ``None``).

    Returns ``{"amcl": AmclParams, "neo_localization2_node": NeoLocalizationParams,
    "ekf_filter_node": EkfParams}``; other nodes in the file are ignored unless
    ``allow_unknown_nodes`` is false. Errors name the file, the dotted key and the rule.
    """
    return load_ros_params(
        path, NODE_SCHEMA, allow_unknown_nodes=allow_unknown_nodes, builtin_folder="params"
    )
