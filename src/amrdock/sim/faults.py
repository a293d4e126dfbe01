"""Fault injection in the simulator (issue #12's fault matrix), outside the stack.

Faults come from a scenario's ``faults:`` block (:class:`~amrdock.config.faults.FaultEntry`:
kind, trigger, duration, parameters) and are applied only where a real fault would be:

* at the **sensor/bus boundary** — a sensor's messages pass through an interceptor that drops,
  freezes or corrupts them before the bus sees them (:class:`LidarFaults`: dead, stale, NaN/inf
  bursts; :class:`CameraFaults`: blackout, over-exposure, motion blur, and a partial marker
  occlusion as an image mask; :class:`MotionFaults`: a wheel-slip spike on ``/wheel/odom`` and
  ``cmd_vel`` latency between the bus and the drive);
* in the **MuJoCo model** — :func:`faulted_world` shapes the simulated world from the start (the
  dock moved from its database pose, a decoy marker with a wrong id, a second dock of the same
  type, a pallet that is not in the map); :class:`ObstacleFaults` moves a mannequin into the
  docking path; :class:`MotionFaults` teleports the robot (kidnapping) without its odometry
  noticing;
* at the **user's side** — cancel and preempt are requests of the user, so
  :class:`ControlFaults` only says *when*; the harness (``eval.bench_faults``) sends them.

The stack is never touched: the database it is given, its map and its nodes are those of the
unfaulted scenario. :class:`FaultInjector` is a scheduler component (100 Hz) that fires and ends
the faults; it reads ground truth only for the ``distance_m`` trigger. Times are sim time (ns
internally, s in the schema); poses are in ``map``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any, cast

import mujoco
import numpy as np
from numpy.typing import NDArray

from amrdock.config.faults import WORLD_FAULTS, FaultEntry, FaultKind
from amrdock.config.scenario import Box, Dock, Mannequin, MarkerSpec, ObstacleKind, Scenario, World
from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import SE3
from amrdock.messages import (
    Image,
    LaserScan,
    Odometry,
    Pose,
    PoseWithCovariance,
    Twist,
    TwistWithCovariance,
    Vector3,
    pose_from_se2,
)
from amrdock.runtime.bus import Bus
from amrdock.sim.session import SimSession

__all__ = [
    "CameraFaults",
    "ControlFaults",
    "FaultInjector",
    "FaultState",
    "LidarFaults",
    "MotionFaults",
    "ObstacleFaults",
    "faulted_world",
    "install_faults",
    "marker_corners_in_map",
]

FAULT_MANNEQUIN = "fault_mannequin"
_HIDDEN_XYZ = (-100.0, -100.0, -50.0)  # a parked mannequin: far outside the world, under the floor


# ----------------------------------------------------------------------------- world faults
def _lateral(pose: SE2, lateral_m: float) -> SE2:
    """``pose`` moved ``lateral_m`` along its own y (beside a dock, facing the same way)."""
    return pose * SE2(0.0, lateral_m, 0.0)


def faulted_world(scenario: Scenario, faults: Sequence[FaultEntry]) -> Scenario:
    """The scenario the simulator builds (ground truth) under ``faults``: the real dock
    (``docks[0]``) moved (``dock_moved``), a decoy dock whose markers have other ids beside it
    (``wrong_marker``), a second dock of the same type beside it (``second_dock``), a pallet
    (``pallet``, not in the stack's map) and a parked mannequin for ``mannequin``. The stack
    keeps the unfaulted scenario's dock database and map."""
    kinds = {f.name for f in faults}
    if not kinds & (WORLD_FAULTS | {FaultKind.MANNEQUIN}):
        return scenario
    dock = scenario.dock()
    docks = list(scenario.docks)
    types = dict(scenario.dock_types)
    boxes = list(scenario.world.boxes)
    people = list(scenario.world.mannequins)
    for f in faults:
        if f.name is FaultKind.DOCK_MOVED:
            moved = dock.pose_se2 * SE2(f.param("dx_m"), f.param("dy_m"), math.radians(f.param("dyaw_deg")))
            docks[0] = replace(docks[0], pose=(moved.x, moved.y, math.degrees(moved.yaw)))
        elif f.name is FaultKind.WRONG_MARKER:
            base = int(f.param("marker_id"))
            dtype = scenario.dock_types[dock.type]
            markers = tuple(replace(m, id=base + i) for i, m in enumerate(dtype.markers))
            types["fault_wrong_marker"] = replace(dtype, markers=markers)
            p = _lateral(dock.pose_se2, f.param("lateral_m"))
            docks.append(Dock(id="fault_wrong_marker", type="fault_wrong_marker", pose=_deg(p)))
        elif f.name is FaultKind.SECOND_DOCK:
            p = _lateral(dock.pose_se2, f.param("lateral_m"))
            docks.append(Dock(id="fault_second_dock", type=dock.type, pose=_deg(p)))
        elif f.name is FaultKind.PALLET:
            boxes.append(
                Box(
                    name="fault_pallet",
                    center=(f.param("x_m"), f.param("y_m")),
                    size=(f.param("length_m"), f.param("width_m"), 1.2),
                    yaw_deg=f.param("yaw_deg"),
                    kind=ObstacleKind.PALLET,
                )
            )
        elif f.name is FaultKind.MANNEQUIN and not any(m.name == FAULT_MANNEQUIN for m in people):
            people.append(
                Mannequin(name=FAULT_MANNEQUIN, center=_HIDDEN_XYZ[:2], radius_m=f.param("radius_m"))
            )
    world: World = replace(scenario.world, boxes=tuple(boxes), mannequins=tuple(people))
    return replace(scenario, docks=tuple(docks), dock_types=types, world=world)


def _deg(p: SE2) -> tuple[float, float, float]:
    return (p.x, p.y, math.degrees(p.yaw))


def marker_corners_in_map(scenario: Scenario, dock_id: str | None = None) -> NDArray[np.float64]:
    """The black squares' corners ``(M, 4, 3)`` (m, ``map``) of a dock's markers, from the
    scenario (ground truth when it is the simulator's)."""
    dock = scenario.dock(dock_id)
    d = dock.pose_se2
    dock3 = SE3.from_xyz_rpy((d.x, d.y, 0.0), (0.0, 0.0, d.yaw))
    out = []
    for mk in scenario.dock_types[dock.type].markers:
        out.append(_square(dock3 * mk.in_dock, mk))
    return np.asarray(out, dtype=np.float64).reshape(-1, 4, 3)


def _square(marker_in_map: SE3, mk: MarkerSpec) -> NDArray[np.float64]:
    h = mk.size_m / 2.0
    local = np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
    return marker_in_map.apply(local)


# ------------------------------------------------------------------------------ bookkeeping
@dataclass(slots=True)
class FaultState:
    """One fault of a run: its entry, when it fired and ended (sim ns; ``None``: not yet)."""

    entry: FaultEntry
    fired_ns: int | None = None
    ended_ns: int | None = None

    def active(self, now_ns: int) -> bool:
        if self.entry.name in WORLD_FAULTS:
            return True
        return self.fired_ns is not None and self.ended_ns is None and now_ns >= self.fired_ns


Transform = Callable[[str, object, int], object | None]


class _Interceptor:
    """Stands between one sensor and the bus: every ``publish`` goes through ``transform``
    (``None`` drops the message); everything else is the bus's."""

    def __init__(self, bus: Bus, transform: Transform) -> None:
        self._bus, self._transform = bus, transform

    def publish(self, name: str, msg: object, *, publisher: str = "") -> None:
        out = self._transform(name, msg, self._bus.now_ns)
        if out is not None:
            self._bus.publish(name, out, publisher=publisher)

    def __getattr__(self, name: str) -> Any:  # noqa: ANN401 (the bus's own attributes)
        return getattr(self._bus, name)


def _intercept(sensor: object, transform: Transform) -> None:
    """Route ``sensor.bus.publish`` through ``transform``."""
    bus = cast(Bus, getattr(sensor, "bus"))  # noqa: B009
    setattr(sensor, "bus", cast(Bus, _Interceptor(bus, transform)))  # noqa: B010


# ---------------------------------------------------------------------------------- sensors
class LidarFaults:
    """``lidar_dead`` (no scans), ``lidar_stale`` (the last scan repeated with its old stamp, as a
    hung driver does) and ``scan_nan`` (a ``fraction`` of beams NaN, +inf or -inf) on the first
    ``count`` lidars of the robot."""

    KINDS = frozenset({FaultKind.LIDAR_DEAD, FaultKind.LIDAR_STALE, FaultKind.SCAN_NAN})

    def __init__(self, session: SimSession, states: Sequence[FaultState], rng: np.random.Generator) -> None:
        self.states = [s for s in states if s.entry.name in self.KINDS]
        self.rng = rng
        self._last: dict[str, LaserScan] = {}
        if not self.states:
            return
        for index, lidar in enumerate(session.lidars):
            _intercept(lidar, self._make(index))

    def _make(self, index: int) -> Transform:
        def transform(topic: str, msg: object, now_ns: int) -> object | None:
            if not isinstance(msg, LaserScan):
                return msg
            out: LaserScan | None = msg
            for s in self.states:
                if not s.active(now_ns) or index >= int(s.entry.param("count")):
                    continue
                kind = s.entry.name
                if kind is FaultKind.LIDAR_DEAD:
                    return None
                if kind is FaultKind.LIDAR_STALE:
                    return self._last.get(topic)  # frozen: the same old message again
                if kind is FaultKind.SCAN_NAN and out is not None:
                    r = out.ranges.copy()
                    hit = np.asarray(self.rng.random(len(r))) < s.entry.param("fraction")
                    bad = np.array([np.nan, np.inf, -np.inf], dtype=np.float32)
                    r[hit] = bad[self.rng.integers(0, 3, int(hit.sum()))]
                    out = replace(out, ranges=r)
            if out is not None:
                self._last[topic] = out
            return out

        return transform


class CameraFaults:
    """``camera_blackout`` (every pixel ``level``), ``camera_overexposure`` (intensities times
    ``gain``, clipped), ``camera_blur`` (horizontal motion blur over ``length_px``) and
    ``marker_occlusion`` (the left ``fraction`` of every marker of the real dock covered by a grey
    mask, placed from the true camera pose) on ``/camera/image_raw``."""

    KINDS = frozenset(
        {
            FaultKind.CAMERA_BLACKOUT,
            FaultKind.CAMERA_OVEREXPOSURE,
            FaultKind.CAMERA_BLUR,
            FaultKind.MARKER_OCCLUSION,
        }
    )

    def __init__(self, session: SimSession, states: Sequence[FaultState]) -> None:
        self.states = [s for s in states if s.entry.name in self.KINDS]
        self.sim = session.sim
        self._k = session.sim.robot.camera.camera_matrix()
        self._corners = marker_corners_in_map(session.sim.scenario)
        if self.states and session.camera is not None:
            _intercept(session.camera, self._transform)

    def _transform(self, topic: str, msg: object, now_ns: int) -> object | None:
        if not isinstance(msg, Image):
            return msg
        img = msg.data
        changed = False
        for s in self.states:
            if not s.active(now_ns):
                continue
            img, changed = self.apply(s.entry, img), True
        return replace(msg, data=img) if changed else msg

    def apply(self, entry: FaultEntry, img: NDArray[np.uint8]) -> NDArray[np.uint8]:
        """``img`` ``(H, W, 3)`` uint8 under the fault ``entry`` (a new array)."""
        kind = entry.name
        if kind is FaultKind.CAMERA_BLACKOUT:
            return np.full_like(img, int(entry.param("level")))
        if kind is FaultKind.CAMERA_OVEREXPOSURE:
            bright: NDArray[np.uint8] = np.clip(img.astype(np.float32) * entry.param("gain"), 0, 255).astype(
                np.uint8
            )
            return bright
        if kind is FaultKind.CAMERA_BLUR:
            return motion_blur(img, int(entry.param("length_px")))
        return self.occlude(img, entry.param("fraction"))

    def marker_boxes_px(self) -> NDArray[np.float64]:
        """Each marker's pixel bounding box ``(M, 4)`` ``(u0, v0, u1, v1)`` in the current view
        (rows with NaN: behind the camera)."""
        cam = self.sim.camera_optical_in_map().inverse()
        pts = cam.apply(self._corners.reshape(-1, 3))
        z = pts[:, 2]
        uv = (self._k @ pts.T).T
        with np.errstate(divide="ignore", invalid="ignore"):
            u, v = uv[:, 0] / z, uv[:, 1] / z
        u[z <= 0.05], v[z <= 0.05] = np.nan, np.nan
        u4, v4 = u.reshape(-1, 4), v.reshape(-1, 4)
        return np.stack([u4.min(1), v4.min(1), u4.max(1), v4.max(1)], axis=1)

    def occlude(self, img: NDArray[np.uint8], fraction: float) -> NDArray[np.uint8]:
        """Grey mask over the left ``fraction`` of each visible marker (and its height)."""
        out = img.copy()
        h, w = img.shape[:2]
        for u0, v0, u1, v1 in self.marker_boxes_px():
            if not np.isfinite([u0, v0, u1, v1]).all():
                continue
            a, b = int(max(0, math.floor(u0 - 2))), int(min(w, math.ceil(u0 + fraction * (u1 - u0))))
            c, d = int(max(0, math.floor(v0 - 2))), int(min(h, math.ceil(v1 + 2)))
            if b > a and d > c:
                out[c:d, a:b] = 128
        return out


def motion_blur(img: NDArray[np.uint8], length_px: int) -> NDArray[np.uint8]:
    """Horizontal box blur of ``length_px`` (camera panning), by a running sum along the rows."""
    n = max(1, length_px)
    pad = np.pad(img.astype(np.float32), ((0, 0), (n // 2, n - 1 - n // 2), (0, 0)), mode="edge")
    cs = np.cumsum(pad, axis=1)
    cs = np.concatenate([np.zeros_like(cs[:, :1]), cs], axis=1)
    out = (cs[:, n:] - cs[:, :-n]) / n
    return np.clip(np.round(out), 0, 255).astype(np.uint8)


# -------------------------------------------------------------------------------- obstacles
class ObstacleFaults:
    """``mannequin``: a person steps ``ahead_m`` in front of the robot on its way to the dock
    contact (true poses) when the fault fires, stands there for the duration and steps out again
    (the parked mannequin of :func:`faulted_world`). ``pallet`` is a world fault."""

    KINDS = frozenset({FaultKind.MANNEQUIN})

    def __init__(self, session: SimSession, states: Sequence[FaultState]) -> None:
        self.states = [s for s in states if s.entry.name in self.KINDS]
        self.sim = session.sim
        names = [m.name for m in session.sim.scenario.world.mannequins]
        self._mocap = (
            session.sim.world.mannequin_mocap[names.index(FAULT_MANNEQUIN)]
            if FAULT_MANNEQUIN in names
            else None
        )
        if self._mocap is not None:
            self._place(*_HIDDEN_XYZ)

    def _place(self, x: float, y: float, z: float) -> None:
        assert self._mocap is not None
        self.sim.data.mocap_pos[self._mocap] = (x, y, z)
        mujoco.mj_forward(self.sim.model, self.sim.data)

    def fire(self, state: FaultState) -> None:
        if self._mocap is None:
            return
        robot = self.sim.true_pose()
        contact = self.sim.scenario.contact_in_map()
        dx, dy = contact.x - robot.x, contact.y - robot.y
        dist = math.hypot(dx, dy)
        ahead = min(state.entry.param("ahead_m"), max(dist - 0.1, 0.0))
        half = 0.5 * max(self.sim.robot.length_m, self.sim.robot.width_m)
        r = state.entry.param("radius_m")
        # ahead_m is the gap between the robot's outline and the person
        s = min(half + r + ahead, dist) / dist if dist > 1e-6 else 0.0
        self._place(robot.x + s * dx, robot.y + s * dy, 0.0)

    def end(self, state: FaultState) -> None:
        if self._mocap is not None:
            self._place(*_HIDDEN_XYZ)


# ----------------------------------------------------------------------------------- motion
class MotionFaults:
    """``kidnap`` (the robot teleported by ``dx_m, dy_m, dyaw_deg`` in its own frame; the wheel
    odometry does not see it), ``wheel_slip`` (the odometry believes it moved ``dx_m`` further and
    turned ``dyaw_deg`` more, spread over the duration, default 0.5 s) and ``cmd_latency`` (every
    ``/cmd_vel`` reaches the drive ``latency_s`` late)."""

    KINDS = frozenset({FaultKind.KIDNAP, FaultKind.WHEEL_SLIP, FaultKind.CMD_LATENCY})

    def __init__(self, session: SimSession, states: Sequence[FaultState]) -> None:
        self.states = [s for s in states if s.entry.name in self.KINDS]
        self.session = session
        self._queue: deque[tuple[int, tuple[float, float, float]]] = deque()
        self._slip_origin: dict[int, SE2] = {}
        if any(s.entry.name is FaultKind.WHEEL_SLIP for s in self.states):
            _intercept(session.odom, self._odom)
        if any(s.entry.name is FaultKind.CMD_LATENCY for s in self.states):
            sim = session.sim
            direct = sim.set_cmd_vel
            self._direct = direct
            setattr(sim, "set_cmd_vel", self._delayed)  # noqa: B010 (between the bus and the drive)

    def _latency_ns(self) -> int | None:
        now = self.session.sim.now_ns
        for s in self.states:
            if s.entry.name is FaultKind.CMD_LATENCY and s.active(now):
                return round(s.entry.param("latency_s") * 1e9)
        return None

    def _delayed(self, vx_mps: float, vy_mps: float, wz_rps: float) -> None:
        lat = self._latency_ns()
        if lat is None and not self._queue:
            self._direct(vx_mps, vy_mps, wz_rps)
            return
        self._queue.append((self.session.sim.now_ns + (lat or 0), (vx_mps, vy_mps, wz_rps)))

    def tick(self, now_ns: int) -> None:
        """Deliver the delayed commands that are due."""
        while self._queue and self._queue[0][0] <= now_ns:
            _, cmd = self._queue.popleft()
            self._direct(*cmd)

    def fire(self, state: FaultState) -> None:
        sim = self.session.sim
        e = state.entry
        if e.name is FaultKind.KIDNAP:
            sim.set_pose(
                sim.true_pose() * SE2(e.param("dx_m"), e.param("dy_m"), math.radians(e.param("dyaw_deg")))
            )
            # the wheels did not turn: set_pose keeps the teleport out of the wheel encoders, the
            # odometry integrates from the new pose on

    def _slip(self, now_ns: int) -> tuple[SE2, tuple[float, float, float]]:
        """The odometry's offset (odom frame, left-multiplied) and extra body twist now."""
        offset, extra = SE2(), (0.0, 0.0, 0.0)
        for s in self.states:
            if s.entry.name is not FaultKind.WHEEL_SLIP or s.fired_ns is None or now_ns < s.fired_ns:
                continue
            dur = s.entry.duration_s or 0.5
            f = min(1.0, (now_ns - s.fired_ns) * 1e-9 / dur)
            at = self._slip_origin.get(id(s))
            if at is None:
                continue
            e = SE2(f * s.entry.param("dx_m"), 0.0, f * math.radians(s.entry.param("dyaw_deg")))
            offset = offset * at * e * at.inverse()
            if f < 1.0:
                extra = (
                    extra[0] + s.entry.param("dx_m") / dur,
                    extra[1],
                    extra[2] + math.radians(s.entry.param("dyaw_deg")) / dur,
                )
        return offset, extra

    def _odom(self, topic: str, msg: object, now_ns: int) -> object | None:
        if not isinstance(msg, Odometry):
            return msg
        for s in self.states:
            if (
                s.entry.name is FaultKind.WHEEL_SLIP
                and s.fired_ns is not None
                and id(s) not in self._slip_origin
            ):
                p = msg.pose.pose
                self._slip_origin[id(s)] = SE2(p.position.x, p.position.y, _yaw(p))
        offset, extra = self._slip(now_ns)
        if not self._slip_origin:
            return msg
        p = msg.pose.pose
        pose = offset * SE2(p.position.x, p.position.y, _yaw(p))
        t = msg.twist.twist
        twist = Twist(
            Vector3(t.linear.x + extra[0], t.linear.y + extra[1], t.linear.z),
            Vector3(t.angular.x, t.angular.y, t.angular.z + extra[2]),
        )
        return replace(
            msg,
            pose=PoseWithCovariance(pose_from_se2(pose), msg.pose.covariance),
            twist=TwistWithCovariance(twist, msg.twist.covariance),
        )


def _yaw(p: Pose) -> float:
    q = p.orientation
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


# ---------------------------------------------------------------------------------- control
class ControlFaults:
    """``cancel`` and ``preempt``: the user cancels the DockRobot goal, or sends a new one, when the
    trigger holds; ``action(kind)`` (the harness's) does it."""

    KINDS = frozenset({FaultKind.CANCEL, FaultKind.PREEMPT})

    def __init__(self, states: Sequence[FaultState], action: Callable[[FaultKind], None] | None) -> None:
        self.states = [s for s in states if s.entry.name in self.KINDS]
        self.action = action

    def fire(self, state: FaultState) -> None:
        if self.action is not None:
            self.action(state.entry.name)


# --------------------------------------------------------------------------------- injector
class FaultInjector:
    """Fires and ends the faults of a run (a scheduler component, ``period_ns`` 10 ms).

    Triggers are relative to :meth:`start` (the goal; sim start until then); the harness reports
    the DockRobot phase with :attr:`phase` (lower-case name, ``None``: no goal).
    """

    def __init__(
        self,
        session: SimSession,
        faults: Sequence[FaultEntry],
        *,
        rng: np.random.Generator,
        control: Callable[[FaultKind], None] | None = None,
    ) -> None:
        self.name = "fault_injector"
        self.period_ns = 10_000_000
        self.session = session
        self.states = [FaultState(f) for f in faults]
        self.origin_ns = session.sim.now_ns
        self.phase: str | None = None
        self.lidar = LidarFaults(session, self.states, rng)
        self.camera = CameraFaults(session, self.states)
        self.obstacles = ObstacleFaults(session, self.states)
        self.motion = MotionFaults(session, self.states)
        self.control = ControlFaults(self.states, control)
        self._contact = session.sim.scenario.contact_in_map()

    def start(self, now_ns: int) -> None:
        """The time origin of the ``at_s`` triggers (the goal was sent)."""
        self.origin_ns = now_ns

    def _due(self, s: FaultState, now_ns: int) -> bool:
        e = s.entry
        if (now_ns - self.origin_ns) * 1e-9 < e.at_s - 1e-9:
            return False
        if e.phase is not None and self.phase != e.phase.value:
            return False
        if e.distance_m is not None:
            p = self.session.sim.true_pose()
            if math.hypot(p.x - self._contact.x, p.y - self._contact.y) > e.distance_m:
                return False
        return True

    def tick(self, now_ns: int) -> None:
        self.motion.tick(now_ns)
        for s in self.states:
            if s.entry.name in WORLD_FAULTS:
                if s.fired_ns is None:
                    s.fired_ns = 0
                continue
            if s.fired_ns is None:
                if self._due(s, now_ns):
                    s.fired_ns = now_ns
                    self._fire(s)
            elif (
                s.ended_ns is None
                and s.entry.duration_s is not None
                and now_ns - s.fired_ns >= round(s.entry.duration_s * 1e9)
            ):
                s.ended_ns = now_ns
                if s.entry.name is FaultKind.MANNEQUIN:
                    self.obstacles.end(s)

    def _fire(self, s: FaultState) -> None:
        kind = s.entry.name
        if kind in ObstacleFaults.KINDS:
            self.obstacles.fire(s)
        elif kind in MotionFaults.KINDS:
            self.motion.fire(s)
        elif kind in ControlFaults.KINDS:
            self.control.fire(s)


def install_faults(
    session: SimSession,
    faults: Sequence[FaultEntry],
    *,
    seed: int,
    control: Callable[[FaultKind], None] | None = None,
) -> FaultInjector:
    """Put ``faults`` on a session built from :func:`faulted_world` and schedule the injector."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(29,)))
    inj = FaultInjector(session, faults, rng=rng, control=control)
    session.scheduler.add(inj, period_ns=inj.period_ns)
    return inj
