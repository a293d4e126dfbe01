"""Simulated sensors as scheduler components: lidars, camera, IMU, wheel odometry,
ground truth, walking mannequins and the ``/cmd_vel`` sink.

Noise and rates are data (scenario ``noise`` and the robot description), and
every component draws from its own ``np.random.Generator``, so streams are
identical for the same seed whatever else runs.
"""

from __future__ import annotations

import itertools
import math
import time

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter

from amrdock.config.scenario import CameraNoise, ImuNoise, LidarNoise, OdomNoise, Scenario
from amrdock.description.robot import CameraSpec, LidarSpec
from amrdock.description.urdf import static_transforms, to_urdf
from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.geometry.se3 import SE3
from amrdock.messages import (
    BatteryState,
    CameraInfo,
    Header,
    Image,
    Imu,
    LaserScan,
    Odometry,
    PoseStamped,
    PoseWithCovariance,
    Quaternion,
    String,
    TFMessage,
    Time,
    TransformStamped,
    Twist,
    TwistWithCovariance,
    Vector3,
    pose_from_se2,
    pose_from_se3,
    transform_from_se3,
)
from amrdock.perception.image_ops import remap_linear
from amrdock.runtime.bus import Bus
from amrdock.sim.camera_model import LensModel, calibrated_intrinsics, camera_twist_in_optical
from amrdock.sim.image_formation import ImageFormation, formation_active
from amrdock.sim.simulator import Simulator

__all__ = [
    "CameraSensor",
    "CmdVelSink",
    "GroundTruth",
    "ImuSensor",
    "LidarSensor",
    "Mannequins",
    "WheelOdometry",
    "camera_info",
    "dock_frames",
    "publish_static",
]


def transform_msg(parent: str, child: str, p: SE3, stamp: Time) -> TransformStamped:
    """TF of ``child`` at pose ``p`` in ``parent``."""
    return TransformStamped(Header(stamp, parent), child, transform_from_se3(p))


def dock_frames(scenario: Scenario) -> list[tuple[str, str, SE3]]:
    """``(parent, child, child_in_parent)`` of the docks as a dock database has them, in ``map``:
    ``dock_contact`` (where ``base_footprint`` is when docked) and ``dock_marker`` (marker
    centre, z out of the face; further markers ``dock_marker_1``, ...). With several docks the
    frames are prefixed by the dock id (``dock_2/dock_contact``)."""
    out: list[tuple[str, str, SE3]] = []
    for dock in scenario.docks:
        prefix = "" if len(scenario.docks) == 1 else f"{dock.id}/"
        dtype = scenario.dock_types[dock.type]
        d = dock.pose_se2
        dock_in_map = SE3.from_xyz_rpy((d.x, d.y, 0.0), (0.0, 0.0, d.yaw))
        c = scenario.contact_in_map(dock.id)
        out.append(("map", f"{prefix}dock_contact", SE3.from_xyz_rpy((c.x, c.y, 0.0), (0.0, 0.0, c.yaw))))
        for i, marker in enumerate(dtype.markers):
            name = f"{prefix}dock_marker" + (f"_{i}" if i else "")
            out.append(("map", name, dock_in_map * marker.in_dock))
    return out


def publish_static(sim: Simulator, bus: Bus) -> None:
    """Latch ``/tf_static`` (robot mounts as robot_state_publisher has them, and the dock
    frames as a dock database has them, :func:`dock_frames`), ``/robot_description`` (the
    URDF) and the ground-truth dock contact poses."""
    stamp = Time.from_ns(sim.now_ns)
    bus.advertise("/tf_static", TFMessage, latched=True)
    frames = [*static_transforms(sim.robot), *dock_frames(sim.scenario)]
    tfs = tuple(transform_msg(p, c, pose, stamp) for p, c, pose in frames)
    bus.publish("/tf_static", TFMessage(tfs))
    bus.advertise("/robot_description", String, latched=True)
    bus.publish("/robot_description", String(to_urdf(sim.robot)))
    for dock in sim.scenario.docks:
        topic = f"/ground_truth/dock/{dock.id}/contact"
        bus.advertise(topic, PoseStamped, latched=True)
        bus.publish(
            topic, PoseStamped(Header(stamp, "map"), pose_from_se2(sim.scenario.contact_in_map(dock.id)))
        )


def se2_exp(vx: float, vy: float, wz: float, t_s: float) -> SE2:
    """Pose reached after ``t_s`` seconds at constant body twist (exact SE(2) exponential)."""
    th = wz * t_s
    if abs(th) < 1e-9:
        return SE2(vx * t_s, vy * t_s, th)
    s, c = math.sin(th), math.cos(th)
    a, b = s / wz, (1.0 - c) / wz
    return SE2(a * vx - b * vy, b * vx + a * vy, th)


class LidarSensor:
    """A planar lidar by ray casting, with the motion during its sweep.

    Publishes ``/<name>/scan`` (``LaserScan`` in frame ``<name>``). Each tick
    ends a sweep: beam ``i`` was measured at ``stamp + i * time_increment``
    (REP: the stamp is the first beam), so the sensor pose of each beam is the
    current true pose moved back along the current twist (rays are cast in
    ``sweep_chunks`` groups sharing an origin; directions are per beam).
    Gaussian range noise, dropouts and no-returns give ``+inf``; returns
    closer than ``range_min`` give ``-inf`` (REP 117).
    """

    def __init__(
        self, sim: Simulator, bus: Bus, index: int, noise: LidarNoise, rng: np.random.Generator
    ) -> None:
        self.spec: LidarSpec = sim.robot.lidars[index]
        self.name = self.spec.name
        self.sim, self.bus, self.noise, self.rng = sim, bus, noise, rng
        self.topic = f"/{self.name}/scan"
        bus.advertise(self.topic, LaserScan)
        spec = self.spec
        n = spec.beams
        self._angles = math.radians(spec.angle_min_deg) + spec.angle_increment_rad * np.arange(n)
        self.period_ns = round(1e9 / spec.rate_hz)
        self.scan_time = 1.0 / spec.rate_hz
        # a rotating head: one revolution per scan, beams spaced by the angular increment
        self.time_increment = self.scan_time * spec.angle_increment_rad / (2.0 * math.pi)
        self._t_rel = (np.arange(n) - (n - 1)) * self.time_increment  # beam time - last beam time (<= 0)
        bounds = np.linspace(0, n, noise.sweep_chunks + 1).round().astype(int)
        self._chunks = [(int(a), int(b)) for a, b in itertools.pairwise(bounds) if b > a]
        self._mount = SE2(spec.xyz[0], spec.xyz[1], math.radians(spec.yaw_deg))
        self._z = spec.xyz[2]
        self.scan_wall_s: list[float] = []  # wall time per scan (casting + noise)

    def tick(self, now_ns: int) -> None:
        t0 = time.perf_counter()
        spec, noise = self.spec, self.noise
        pose = self.sim.true_pose()
        vx, vy, wz = (float(v) for v in self.sim.true_twist())
        ranges = np.empty(spec.beams, dtype=np.float64)
        dirs = np.zeros((spec.beams, 3))
        for a, b in self._chunks:
            tau = float(self._t_rel[(a + b - 1) // 2])
            sensor = pose * se2_exp(vx, vy, wz, tau) * self._mount
            ang = sensor.yaw + self._angles[a:b] + wz * (self._t_rel[a:b] - tau)
            dirs[a:b, 0] = np.cos(ang)
            dirs[a:b, 1] = np.sin(ang)
            origin = np.array([sensor.x, sensor.y, self._z])
            ranges[a:b] = self.sim.cast_rays(origin, dirs[a:b], spec.range_max_m)
        hit = np.isfinite(ranges)
        if noise.range_std_m > 0:
            ranges[hit] += self.rng.normal(0.0, noise.range_std_m, int(hit.sum()))
        if noise.dropout_prob > 0:
            ranges[self.rng.random(spec.beams) < noise.dropout_prob] = np.inf
        ranges[np.isfinite(ranges) & (ranges > spec.range_max_m)] = np.inf
        ranges[np.isfinite(ranges) & (ranges < spec.range_min_m)] = -np.inf
        stamp_ns = now_ns - round((spec.beams - 1) * self.time_increment * 1e9)
        msg = LaserScan(
            header=Header(Time.from_ns(max(0, stamp_ns)), spec.name),
            angle_min=math.radians(spec.angle_min_deg),
            angle_max=math.radians(spec.angle_max_deg),
            angle_increment=spec.angle_increment_rad,
            time_increment=self.time_increment,
            scan_time=self.scan_time,
            range_min=spec.range_min_m,
            range_max=spec.range_max_m,
            ranges=ranges.astype(np.float32),
        )
        self.scan_wall_s.append(time.perf_counter() - t0)
        self.bus.publish(self.topic, msg)


def camera_info(
    spec: CameraSpec,
    stamp: Time,
    *,
    k: NDArray[np.float64] | None = None,
    d: NDArray[np.float64] | None = None,
) -> CameraInfo:
    """CameraInfo of the camera: by default the exact pinhole intrinsics of the rendered image
    (no distortion, pixel-centre convention); ``k`` ``(3, 3)`` and ``d`` ``(5,)`` (plumb_bob)
    publish a calibration instead (``P`` is then ``K`` of the raw image, as for an
    unrectified monocular camera)."""
    k = spec.camera_matrix() if k is None else np.asarray(k, dtype=np.float64).reshape(3, 3)
    p = np.zeros((3, 4))
    p[:, :3] = k
    return CameraInfo(
        header=Header(stamp, "camera_optical"),
        height=spec.height,
        width=spec.width,
        distortion_model="plumb_bob",
        d=np.zeros(5) if d is None else np.asarray(d, dtype=np.float64).reshape(5).copy(),
        k=k.reshape(-1),
        r=np.eye(3).reshape(-1),
        p=p.reshape(-1),
    )


class CameraSensor:
    """Offscreen RGB camera: ``/camera/image_raw`` (rgb8) and ``/camera/camera_info``.

    The image goes through the true lens (distortion by remapping a larger
    pinhole render, a rolling shutter while moving: :mod:`amrdock.sim.camera_model`)
    and image formation (:mod:`amrdock.sim.image_formation`: blur, exposure, noise,
    gamma, JPEG) as the scenario's ``noise.camera`` asks. With none of those set,
    pixel noise is Gaussian with ``pixel_std`` (drawn from a bank of pre-generated
    frames at random offsets, so it is cheap and seeded) with optional Gaussian blur.
    ``/camera/camera_info`` carries the *calibrated* intrinsics (slightly wrong as the
    scenario says); the truth is :attr:`true_k` / :attr:`true_d` (and :attr:`lens`).
    Also publishes the true optical pose on ``/ground_truth/camera_pose``.
    :attr:`frame_ms` is the wall time per frame of the camera model and image
    formation (not the render).
    """

    N_BANK = 8

    def __init__(self, sim: Simulator, bus: Bus, noise: CameraNoise, rng: np.random.Generator) -> None:
        self.name = "camera"
        self.sim, self.bus, self.noise, self.rng = sim, bus, noise, rng
        self.spec = sim.robot.camera
        self.period_ns = round(1e9 / self.spec.rate_hz)
        bus.advertise("/camera/image_raw", Image)
        bus.advertise("/camera/camera_info", CameraInfo)
        bus.advertise("/ground_truth/camera_pose", PoseStamped)
        self.lens = LensModel.build(self.spec, noise.distortion, scenario=sim.scenario.id)
        self.true_k, self.true_d = self.lens.k, self.lens.d
        self.calibrated_k, self.calibrated_d = calibrated_intrinsics(self.true_k, self.true_d, noise)
        optical = self.spec.optical_in_base
        self._mount = (optical.rotation, optical.translation)
        self.frame_ms: list[float] = []
        self._lens_ms = 0.0
        shape = (self.spec.height, self.spec.width, 3)
        self.formation = ImageFormation(noise, shape, rng) if formation_active(noise) else None
        n = self.spec.height * self.spec.width * 3
        self._bank: NDArray[np.int16] | None = None
        if noise.pixel_std > 0 and self.formation is None:
            self._bank = np.clip(
                np.round(rng.normal(0.0, noise.pixel_std, (self.N_BANK, n))), -128, 127
            ).astype(np.int16)
        self._buf = np.empty(n, dtype=np.int16)

    def _degrade(self, img: NDArray[np.uint8]) -> NDArray[np.uint8]:
        if self.noise.blur_sigma_px > 0:
            s = self.noise.blur_sigma_px
            img = gaussian_filter(img, sigma=(s, s, 0), mode="nearest")
        if self._bank is None:
            return img
        flat = img.reshape(-1)
        k = int(self.rng.integers(self.N_BANK))
        off = int(self.rng.integers(flat.shape[0]))
        noise = self._bank[k]
        buf = self._buf
        n = flat.shape[0]
        np.add(flat[: n - off], noise[off:], out=buf[: n - off], casting="unsafe")
        np.add(flat[n - off :], noise[:off], out=buf[n - off :], casting="unsafe")
        np.clip(buf, 0, 255, out=buf)
        return buf.astype(np.uint8).reshape(img.shape)

    def _through_lens(self) -> NDArray[np.uint8]:
        """The render seen through the true lens and shutter ``(H, W, 3)``."""
        lens, nz = self.lens, self.noise
        rolling = nz.rolling_shutter_line_s > 0.0
        if not lens.distorted and not rolling:
            return self.sim.render_camera()
        raw = self.sim.render_camera(
            height=lens.render_height, width=lens.render_width, fovy_deg=lens.render_fovy_deg
        )
        t0 = time.perf_counter()
        tw = self.sim.true_twist()
        if rolling and float(np.abs(tw).max()) > 1e-6:
            v, w = camera_twist_in_optical(tw, *self._mount)
            mx, my = lens.rolling_maps(v, w, nz.rolling_shutter_line_s, nz.rolling_shutter_depth_m)
        elif lens.map_x is not None and lens.map_y is not None:
            mx, my = lens.map_x, lens.map_y
        else:
            self._lens_ms = 1e3 * (time.perf_counter() - t0)
            return raw
        out = remap_linear(raw, mx, my)
        self._lens_ms = 1e3 * (time.perf_counter() - t0)
        return out

    def tick(self, now_ns: int) -> None:
        self._lens_ms = 0.0
        img = self._through_lens()
        t0 = time.perf_counter()
        img = self.formation.apply(img) if self.formation is not None else self._degrade(img)
        self.frame_ms.append(self._lens_ms + 1e3 * (time.perf_counter() - t0))
        stamp = Time.from_ns(now_ns)
        h, w = img.shape[:2]
        self.bus.publish(
            "/camera/image_raw",
            Image(Header(stamp, "camera_optical"), h, w, "rgb8", 0, 3 * w, img),
        )
        self.bus.publish(
            "/camera/camera_info", camera_info(self.spec, stamp, k=self.calibrated_k, d=self.calibrated_d)
        )
        self.bus.publish(
            "/ground_truth/camera_pose",
            PoseStamped(Header(stamp, "map"), pose_from_se3(self.sim.camera_optical_in_map())),
        )


class ImuSensor:
    """``/imu/data``: yaw rate with noise and a random-walk bias, specific force; no orientation."""

    def __init__(self, sim: Simulator, bus: Bus, noise: ImuNoise, rng: np.random.Generator) -> None:
        self.name = "imu"
        self.sim, self.bus, self.noise, self.rng = sim, bus, noise, rng
        self.period_ns = round(1e9 / sim.robot.imu.rate_hz)
        self.bias_rps = (
            float(rng.normal(0.0, noise.gyro_bias_std_rps)) if noise.gyro_bias_std_rps > 0 else 0.0
        )
        bus.advertise("/imu/data", Imu)
        g2 = noise.gyro_std_rps**2
        a2 = noise.accel_std_mps2**2
        self._gcov = np.diag([g2, g2, g2]).reshape(-1)
        self._acov = np.diag([a2, a2, a2]).reshape(-1)
        self._ocov = np.zeros(9)
        self._ocov[0] = -1.0

    def tick(self, now_ns: int) -> None:
        nz = self.noise
        dt = self.period_ns * 1e-9
        if nz.gyro_bias_walk_rps > 0:
            self.bias_rps += float(self.rng.normal(0.0, nz.gyro_bias_walk_rps * math.sqrt(dt)))
        tw = self.sim.true_twist()
        # inertial acceleration in the base frame (R^T a_world = dv_b/dt + w x v_b), plus gravity reaction
        ax, ay = (float(v) for v in self.sim.true_accel())
        g = self.rng.normal(0.0, nz.gyro_std_rps, 3) if nz.gyro_std_rps > 0 else np.zeros(3)
        a = self.rng.normal(0.0, nz.accel_std_mps2, 3) if nz.accel_std_mps2 > 0 else np.zeros(3)
        msg = Imu(
            header=Header(Time.from_ns(now_ns), "imu_link"),
            orientation=Quaternion(0.0, 0.0, 0.0, 1.0),
            orientation_covariance=self._ocov,
            angular_velocity=Vector3(float(g[0]), float(g[1]), float(tw[2] + self.bias_rps + g[2])),
            angular_velocity_covariance=self._gcov,
            linear_acceleration=Vector3(float(ax + a[0]), float(ay + a[1]), float(9.81 + a[2])),
            linear_acceleration_covariance=self._acov,
        )
        self.bus.publish("/imu/data", msg)


class WheelOdometry:
    """``/wheel/odom``: dead-reckoned pose in ``odom`` from the wheel encoders.

    Each period the wheels' rotations (:meth:`Simulator.wheel_encoders`: what the wheels
    turned, so the gain errors and the slip of ``noise.base`` are in it, not hidden)
    become a body increment ``(dx, dy, dyaw)`` through the nominal mecanum geometry; it
    gets zero-mean noise of the nav2 omni motion model: ``std_rot = a1|dyaw| + a2|d|``,
    ``std_trans = a3|d| + a4|dyaw|``, ``std_strafe = a4|dyaw| + a5|d|``. The reported
    covariances add what the wheels' gain tolerance ``gain_std`` (fraction, per wheel, as
    the drive's data sheet gives it) makes of the increment: ``gain_std^2 J+ diag(dw^2) J+^T``.
    """

    def __init__(
        self,
        sim: Simulator,
        bus: Bus,
        noise: OdomNoise,
        rng: np.random.Generator,
        *,
        gain_std: float = 0.0,
    ) -> None:
        self.name = "wheel_odom"
        self.sim, self.bus, self.noise, self.rng = sim, bus, noise, rng
        self.gain_std = gain_std
        self.period_ns = round(1e9 / sim.robot.odom_rate_hz)
        bus.advertise("/wheel/odom", Odometry)
        self._last_enc = sim.wheel_encoders()
        self.pose = SE2()  # odom frame starts at the robot's start pose
        self._var = np.zeros(3)

    def tick(self, now_ns: int) -> None:
        enc = self.sim.wheel_encoders()
        dw = enc - self._last_enc
        dx, dy, dth = (float(v) for v in self.sim.drive.odometry_twist(dw))
        self._last_enc = enc
        jp = self.sim.drive.jac_pinv
        g_var = np.diag((self.gain_std**2) * (jp * dw**2) @ jp.T)  # (3,): dx, dy, dyaw
        inc = se2_exp(dx, dy, dth, 1.0)
        nz = self.noise
        d = math.hypot(inc.x, inc.y)
        dr = abs(inc.yaw)
        s_rot = nz.alpha1 * dr + nz.alpha2 * d
        s_trans = nz.alpha3 * d + nz.alpha4 * dr
        s_strafe = nz.alpha4 * dr + nz.alpha5 * d
        e = self.rng.standard_normal(3)
        if d > 1e-12:
            ux, uy = inc.x / d, inc.y / d
        else:
            ux, uy = 1.0, 0.0
        # translation noise along the motion, strafe noise across it
        ex = e[0] * s_trans * ux - e[1] * s_strafe * uy
        ey = e[0] * s_trans * uy + e[1] * s_strafe * ux
        noisy = SE2(inc.x + ex, inc.y + ey, wrap_angle(inc.yaw + e[2] * s_rot))
        self.pose = self.pose * noisy
        var = np.array([s_trans**2 + s_strafe**2, s_trans**2 + s_strafe**2, s_rot**2]) + g_var
        self._var += var
        dt = self.period_ns * 1e-9
        pc = np.zeros((6, 6))
        pc[0, 0], pc[1, 1], pc[5, 5] = self._var
        pc[2, 2] = pc[3, 3] = pc[4, 4] = 1e6
        tc = np.zeros((6, 6))
        tc[0, 0] = var[0] / dt**2 + 1e-6
        tc[1, 1] = var[1] / dt**2 + 1e-6
        tc[5, 5] = var[2] / dt**2 + 1e-6
        tc[2, 2] = tc[3, 3] = tc[4, 4] = 1e6
        msg = Odometry(
            header=Header(Time.from_ns(now_ns), "odom"),
            child_frame_id="base_footprint",
            pose=PoseWithCovariance(pose_from_se2(self.pose), pc.reshape(-1)),
            twist=TwistWithCovariance(
                Twist(Vector3(noisy.x / dt, noisy.y / dt, 0.0), Vector3(0.0, 0.0, noisy.yaw / dt)),
                tc.reshape(-1),
            ),
        )
        self.bus.publish("/wheel/odom", msg)


class GroundTruth:
    """``/ground_truth/odom``: true ``base_footprint`` pose in ``map`` and body twist."""

    def __init__(self, sim: Simulator, bus: Bus, rate_hz: float) -> None:
        self.name = "ground_truth"
        self.sim, self.bus = sim, bus
        self.period_ns = round(1e9 / rate_hz)
        bus.advertise("/ground_truth/odom", Odometry)

    def tick(self, now_ns: int) -> None:
        tw = self.sim.true_twist()
        msg = Odometry(
            header=Header(Time.from_ns(now_ns), "map"),
            child_frame_id="base_footprint",
            pose=PoseWithCovariance(pose_from_se2(self.sim.true_pose())),
            twist=TwistWithCovariance(
                Twist(Vector3(float(tw[0]), float(tw[1]), 0.0), Vector3(0.0, 0.0, float(tw[2])))
            ),
        )
        self.bus.publish("/ground_truth/odom", msg)


class Mannequins:
    """Walks the scenario's mannequins along their waypoint loops (mocap bodies).

    People do not walk into a robot: a walker whose next step would be within
    ``courtesy_m`` of the robot's footprint, now or where the robot will be within
    1.5 s at its current twist, and not further from it, waits where it is,
    and walks on once the robot has moved out of its way; after ``patience_s`` of
    waiting it turns back (walks its loop the other way).
    """

    def __init__(
        self, sim: Simulator, rate_hz: float = 50.0, *, courtesy_m: float = 0.3, patience_s: float = 2.0
    ) -> None:
        self.name = "mannequins"
        self.sim = sim
        self.period_ns = round(1e9 / rate_hz)
        self.courtesy_m, self.patience_s = courtesy_m, patience_s
        self._walkers = [
            (i, np.array([m.center, *m.waypoints], dtype=np.float64), m.speed_mps, m.radius_m)
            for i, m in enumerate(sim.scenario.world.mannequins)
            if m.waypoints and m.speed_mps > 0
        ]
        self._s = [0.0 for _ in self._walkers]  # arc length walked along each loop (m)
        self._dir = [1.0 for _ in self._walkers]  # +1 along the loop, -1 back
        self._waited = [0.0 for _ in self._walkers]  # s spent waiting for the robot
        self._last_ns: int | None = None
        hx, hy = sim.robot.length_m / 2.0, sim.robot.width_m / 2.0
        self._half = (hx, hy)

    def _gap(self, p: np.ndarray, ahead_s: float = 0.0) -> float:
        """Distance (m) from ``p`` (map) to the robot's footprint rectangle (true pose, or where
        its true twist takes it in ``ahead_s``)."""
        pose = self.sim.true_pose()
        if ahead_s > 0.0:
            tw = self.sim.true_twist()
            pose = pose * se2_exp(float(tw[0]), float(tw[1]), float(tw[2]), ahead_s)
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        dx, dy = p[0] - pose.x, p[1] - pose.y
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        ex, ey = max(abs(lx) - self._half[0], 0.0), max(abs(ly) - self._half[1], 0.0)
        return math.hypot(ex, ey)

    @staticmethod
    def _at(loop: np.ndarray, seg: np.ndarray, s: float) -> np.ndarray:
        cum = np.cumsum(seg)
        k = min(int(np.searchsorted(cum, s, side="right")), seg.shape[0] - 1)
        s0 = float(cum[k - 1]) if k > 0 else 0.0
        f = (s - s0) / seg[k] if seg[k] > 0 else 0.0
        out: np.ndarray = loop[k] + f * (loop[k + 1] - loop[k])
        return out

    def tick(self, now_ns: int) -> None:
        dt = 0.0 if self._last_ns is None else (now_ns - self._last_ns) * 1e-9
        self._last_ns = now_ns
        for j, (i, pts, speed, radius) in enumerate(self._walkers):
            loop = np.vstack([pts, pts[:1]])
            seg = np.linalg.norm(np.diff(loop, axis=0), axis=1)
            total = float(seg.sum())
            here = self._at(loop, seg, self._s[j] % total)
            s_next = self._s[j] + self._dir[j] * speed * dt
            nxt = self._at(loop, seg, s_next % total)
            g_next = self._gap(nxt)
            # nor do they step in front of a moving one: where it will be in the next 1.5 s counts
            g_ahead = min(self._gap(nxt, t) for t in (0.5, 1.0, 1.5))
            closing = g_next <= self._gap(here) + 1e-6 or g_ahead <= min(
                self._gap(here, t) for t in (0.5, 1.0, 1.5)
            )
            if min(g_next, g_ahead) - radius < self.courtesy_m and closing:
                nxt = here  # wait for the robot
                self._waited[j] += dt
                if self._waited[j] > self.patience_s:
                    self._dir[j], self._waited[j] = -self._dir[j], 0.0
            else:
                self._s[j], self._waited[j] = s_next, 0.0
            self.sim.set_mocap(i, float(nxt[0]), float(nxt[1]))


class Battery:
    """``/battery_state``: a 24 V pack that charges while the robot's plates touch a dock's contacts.

    The contacts are MuJoCo geoms (:mod:`amrdock.sim.world`): per dock two spring-loaded
    plungers and, on the robot's front face, two plates. A pair is closed when MuJoCo's
    signed distance between plate and plunger (``mj_geomDistance``) is at most 0: the plate
    is within the plunger's stroke (past it, the charger's over-travel switch opens). When
    both pairs of a dock have been closed for
    ``close_s`` (the charger's handshake), it delivers ``charge_current_a``; otherwise the
    robot draws ``idle_current_a``. The geometry makes the closing tolerances: +-10 mm along
    the dock axis, +-15 mm across it (plunger on plate) and about 1.7 deg of yaw (a turn
    moves the plates across), less when the errors combine.
    """

    def __init__(
        self,
        sim: Simulator,
        bus: Bus,
        *,
        rate_hz: float = 10.0,
        close_s: float = 0.3,
        charge_current_a: float = 8.0,
        idle_current_a: float = -2.0,
        capacity_ah: float = 60.0,
        start_percentage: float = 0.6,
    ) -> None:
        self.name = "battery"
        self.sim, self.bus = sim, bus
        self.period_ns = round(1e9 / rate_hz)
        self.close_s, self.charge_a, self.idle_a = close_s, charge_current_a, idle_current_a
        self.capacity_ah = capacity_ah
        self.charge_ah = start_percentage * capacity_ah
        self._pairs = sim.world.charge_pads
        self._on_since_ns: int | None = None
        self._last_ns: int | None = None
        bus.advertise("/battery_state", BatteryState)

    def pad_distances(self) -> list[list[float]]:
        """Signed distance (m) of each robot plate to its plunger, per dock (ground truth, MuJoCo;
        at most 0: they overlap)."""
        m, d = self.sim.model, self.sim.data
        return [
            [float(mujoco.mj_geomDistance(m, d, a, b, 0.1, None)) for a, b in pairs] for pairs in self._pairs
        ]

    def on_contacts(self) -> bool:
        """Whether every contact pair of some dock is closed now (ground truth)."""
        return any(all(dist <= 0.0 for dist in dock) for dock in self.pad_distances() if dock)

    def tick(self, now_ns: int) -> None:
        touching = self.on_contacts()
        if not touching:
            self._on_since_ns = None
        elif self._on_since_ns is None:
            self._on_since_ns = now_ns
        charging = self._on_since_ns is not None and now_ns - self._on_since_ns >= self.close_s * 1e9
        current = self.charge_a if charging else self.idle_a
        if self._last_ns is not None:
            self.charge_ah = min(
                self.capacity_ah,
                max(0.0, self.charge_ah + current * (now_ns - self._last_ns) * 1e-9 / 3600.0),
            )
        self._last_ns = now_ns
        status = (
            BatteryState.POWER_SUPPLY_STATUS_CHARGING
            if charging
            else BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
        )
        self.bus.publish(
            "/battery_state",
            BatteryState(
                Header(Time.from_ns(now_ns), "base_footprint"),
                voltage=24.0 + (0.8 if charging else 0.0),
                current=current,
                charge=self.charge_ah,
                capacity=self.capacity_ah,
                percentage=self.charge_ah / self.capacity_ah,
                power_supply_status=status,
            ),
        )


class CmdVelSink:
    """Feeds ``/cmd_vel`` (``Twist`` in ``base_footprint``) to the drive."""

    def __init__(self, sim: Simulator, bus: Bus) -> None:
        self.sim = sim
        bus.advertise("/cmd_vel", Twist)
        bus.subscribe("/cmd_vel", self._on_twist)

    def _on_twist(self, msg: object) -> None:
        assert isinstance(msg, Twist)
        self.sim.set_cmd_vel(msg.linear.x, msg.linear.y, msg.angular.z)
