"""Marker and marker-rig pose from corners: IPPE (both solutions), joint PnP, planar PnP.

Frames: ``camera`` is the camera optical frame (z forward, x right, y down);
a marker frame has its origin at the marker centre, x right, y up, z out of
the face; a *rig* frame is any frame the markers of one dock are fixed in
(``amrdock`` uses ``dock_contact``). Pixels follow the OpenCV pixel-centre
convention and are undistorted before any numpy projection.

A single square marker has two IPPE solutions (the planar-pose ambiguity or
"flip"); :func:`ippe_square` keeps both with their reprojection errors.
:func:`solve_rig` (6 DOF) and :func:`solve_rig_planar` (3 DOF: x, y, yaw of
the rig on the floor, with the camera mount known) start from every IPPE
solution of every marker, refine jointly over all corners and return the
distinct local minima sorted by reprojection error, so a caller can resolve
the ambiguity with the error ratio, time and geometry.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypeVar

import cv2
import numpy as np
from numpy.typing import NDArray

from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.geometry.se3 import SE3
from amrdock.perception.camera import PinholeCamera
from amrdock.perception.detector import Detection
from amrdock.perception.errors import PerceptionError

__all__ = [
    "PlanarSolution",
    "PoseCandidate",
    "Rig",
    "RigMarker",
    "RigSolution",
    "ippe_square",
    "marker_object_points",
    "marker_yaw_in_camera",
    "planar_information",
    "pnp_iterative",
    "se2_of",
    "se3_of",
    "solve_rig",
    "solve_rig_planar",
]

F64 = NDArray[np.float64]


def marker_object_points(size_m: float) -> F64:
    """Corners ``(4, 3)`` (m) in the marker frame: TL, TR, BR, BL (OpenCV's IPPE_SQUARE order)."""
    h = size_m / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def se3_of(p: SE2) -> SE3:
    """A planar pose as a spatial one (z = 0, rotation about z)."""
    c, s = math.cos(p.yaw), math.sin(p.yaw)
    return SE3(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array([p.x, p.y, 0.0]))


def se2_of(p: SE3) -> SE2:
    """The floor projection of a spatial pose: x, y and the heading of its x axis."""
    r = p.rotation
    return SE2(float(p.translation[0]), float(p.translation[1]), math.atan2(float(r[1, 0]), float(r[0, 0])))


def marker_yaw_in_camera(marker_in_camera: SE3) -> float:
    """Heading (rad) of the marker normal about the camera's vertical axis (-y optical)."""
    n = marker_in_camera.rotation[:, 2]
    return math.atan2(float(n[0]), float(-n[2]))


def _se3(rvec: F64, tvec: F64) -> SE3:
    rot, _ = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64).reshape(3, 1))
    return SE3(np.asarray(rot, dtype=np.float64), np.asarray(tvec, dtype=np.float64).reshape(3).copy())


def _so3_exp(w: F64) -> F64:
    """Rotation matrix of a rotation vector (rad), numerically safe near zero."""
    th = float(np.linalg.norm(w))
    k = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    a = 1.0 if th < 1e-8 else math.sin(th) / th
    b = 0.0 if th < 1e-8 else (1.0 - math.cos(th)) / th**2
    out: F64 = np.eye(3) + a * k + b * (k @ k)
    return out


# The marker frame rotated 180 deg about its x axis (y down, z into the face).
_FLIP_X = np.diag([1.0, -1.0, -1.0])
# Image corners of the flipped frame in IPPE_SQUARE's required object-point order.
_FLIPPED_ORDER = np.array([3, 2, 1, 0])


def _reproj_rms(camera: PinholeCamera, pose: SE3, obj: F64, img: F64) -> float:
    pc = pose.apply(obj)
    if (pc[:, 2] <= 1e-6).any():
        return math.inf
    return float(np.sqrt(np.mean(np.sum((camera.project(pc) - img) ** 2, axis=1))))


@dataclass(frozen=True, slots=True)
class PoseCandidate:
    """One pose solution of a single marker: ``marker_in_camera`` and its RMS reprojection error (px)."""

    marker_in_camera: SE3
    reproj_rms_px: float


def _ideal(corners_px: F64, camera: PinholeCamera) -> tuple[F64, PinholeCamera]:
    c = np.asarray(corners_px, dtype=np.float64).reshape(-1, 2)
    if camera.distorted:
        return camera.undistort_px(c), camera.ideal()
    return c, camera


def ippe_square(corners_px: F64, size_m: float, camera: PinholeCamera) -> tuple[PoseCandidate, ...]:
    """Both IPPE solutions of one square marker, best (lowest reprojection error) first.

    ``corners_px`` ``(4, 2)`` in the detector convention. Uses
    ``cv2.solvePnPGeneric(..., flags=cv2.SOLVEPNP_IPPE_SQUARE)`` on the marker
    frame rotated 180 deg about x: a marker facing an upright camera is a
    rotation of almost exactly 180 deg, where OpenCV 5.0's rotation-vector
    round trip inside IPPE loses the rotation (tens of px of reprojection
    error); in the flipped frame the same pose is a rotation near zero.
    Reprojection errors (RMS, px) are computed here (OpenCV 5.0 reports
    wrong values). For a marker exactly frontal and centred, where the two
    solutions coincide and IPPE returns NaN, ``SOLVEPNP_SQPNP`` gives the one
    solution. Returns an empty tuple if no solution is found.
    """
    img, cam = _ideal(corners_px, camera)
    obj = marker_object_points(size_m)
    try:
        n, rvecs, tvecs, _ = cv2.solvePnPGeneric(
            obj, img[_FLIPPED_ORDER].reshape(4, 1, 2), cam.k, None, flags=cv2.SOLVEPNP_IPPE_SQUARE
        )
    except cv2.error as exc:
        raise PerceptionError(f"solvePnPGeneric(IPPE_SQUARE) failed: {exc}") from exc
    out: list[PoseCandidate] = []
    for i in range(int(n)):
        flipped = _se3(np.asarray(rvecs[i], dtype=np.float64), np.asarray(tvecs[i], dtype=np.float64))
        pose = SE3(flipped.rotation @ _FLIP_X, flipped.translation)
        rms = _reproj_rms(cam, pose, obj, img)
        if math.isfinite(rms):
            out.append(PoseCandidate(pose, rms))
    if not out:
        # IPPE is degenerate for a marker exactly centred and frontal (both solutions coincide,
        # OpenCV returns NaN): SQPnP finds the single solution.
        ok, rvec, tvec = cv2.solvePnP(
            obj, img[_FLIPPED_ORDER].reshape(4, 1, 2), cam.k, None, flags=cv2.SOLVEPNP_SQPNP
        )
        if ok:
            flipped = _se3(np.asarray(rvec, dtype=np.float64), np.asarray(tvec, dtype=np.float64))
            pose = SE3(flipped.rotation @ _FLIP_X, flipped.translation)
            rms = _reproj_rms(cam, pose, obj, img)
            if math.isfinite(rms):
                out.append(PoseCandidate(pose, rms))
    out.sort(key=lambda c: c.reproj_rms_px)
    return tuple(out)


def pnp_iterative(corners_px: F64, size_m: float, camera: PinholeCamera) -> PoseCandidate | None:
    """One pose by ``cv2.SOLVEPNP_ITERATIVE`` (what ``estimatePoseSingleMarkers`` did; ros2_aruco)."""
    obj = marker_object_points(size_m)
    img = np.asarray(corners_px, dtype=np.float64).reshape(4, 1, 2)
    try:
        ok, rvec, tvec = cv2.solvePnP(obj, img, camera.k, camera.d, flags=cv2.SOLVEPNP_ITERATIVE)
    except cv2.error as exc:
        raise PerceptionError(f"solvePnP(ITERATIVE) failed: {exc}") from exc
    if not ok:
        return None
    pose = _se3(np.asarray(rvec, dtype=np.float64), np.asarray(tvec, dtype=np.float64))
    proj = camera.project(pose.apply(obj))
    rms = float(np.sqrt(np.mean(np.sum((proj - img.reshape(4, 2)) ** 2, axis=1))))
    return PoseCandidate(pose, rms)


@dataclass(frozen=True, slots=True)
class RigMarker:
    """A marker of a rig: id, dictionary, black-square side (m) and its pose in the rig frame."""

    marker_id: int
    dictionary: str
    size_m: float
    in_rig: SE3

    @staticmethod
    def from_corners(marker_id: int, dictionary: str, corners_in_rig: F64) -> RigMarker:
        """A marker from its corners ``(4, 3)`` (TL, TR, BR, BL, m) in the rig frame, e.g. a board's
        ``getObjPoints()``; raises :class:`PerceptionError` if they are not a square."""
        c = np.asarray(corners_in_rig, dtype=np.float64).reshape(4, 3)
        x = c[1] - c[0]
        y = c[0] - c[3]
        side = float(np.linalg.norm(x))
        if (
            side <= 0.0
            or abs(float(np.linalg.norm(y)) - side) > 1e-5 * side
            or abs(float(x @ y)) > 1e-5 * side * side
        ):
            raise PerceptionError(f"marker {marker_id}: corners are not a square")
        ex = x / side
        ey = y / side
        rot = np.stack([ex, ey, np.cross(ex, ey)], axis=1)
        return RigMarker(marker_id, dictionary, side, SE3(rot, c.mean(axis=0)))


@dataclass(frozen=True, slots=True)
class Rig:
    """Markers fixed in one rig frame (ids unique per dictionary)."""

    markers: tuple[RigMarker, ...]

    def __post_init__(self) -> None:
        keys = [(m.dictionary, m.marker_id) for m in self.markers]
        if not keys:
            raise PerceptionError("a rig needs at least one marker")
        if len(set(keys)) != len(keys):
            raise PerceptionError("rig marker ids must be unique per dictionary")

    def find(self, det: Detection) -> int | None:
        """Index of the rig marker a detection belongs to, or ``None``."""
        for i, m in enumerate(self.markers):
            if m.marker_id == det.marker_id and m.dictionary == det.dictionary:
                return i
        return None

    def corners_in_rig(self, index: int) -> F64:
        m = self.markers[index]
        return m.in_rig.apply(marker_object_points(m.size_m))


@dataclass(frozen=True, slots=True)
class RigSolution:
    """A local minimum of the joint reprojection error: ``rig_in_camera`` and its RMS error (px)."""

    rig_in_camera: SE3
    reproj_rms_px: float
    n_markers: int


@dataclass(frozen=True, slots=True)
class PlanarSolution:
    """A local minimum of the planar fit: ``rig_in_base`` (x, y, yaw on the floor),
    RMS reprojection error (px), and the Gauss-Newton information ``J^T J`` ``(3, 3)``
    (px^-2 units removed: multiply its inverse by the corner variance, px^2)."""

    rig_in_base: SE2
    rig_in_camera: SE3
    reproj_rms_px: float
    information: F64
    n_markers: int


def _matched(detections: Sequence[Detection], rig: Rig) -> list[tuple[int, Detection]]:
    out: list[tuple[int, Detection]] = []
    seen: set[int] = set()
    for d in detections:
        i = rig.find(d)
        if i is not None and i not in seen:
            seen.add(i)
            out.append((i, d))
    return out


def _seeds(
    matched: Sequence[tuple[int, Detection]], rig: Rig, camera: PinholeCamera, max_seed_markers: int
) -> list[SE3]:
    """Rig-in-camera initial guesses: both IPPE solutions of the largest markers."""

    def area(d: Detection) -> float:
        c = d.corners_px
        x, y = c[:, 0], c[:, 1]
        return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))

    ranked = sorted(matched, key=lambda m: -area(m[1]))[:max_seed_markers]
    seeds: list[SE3] = []
    for i, d in ranked:
        mk = rig.markers[i]
        for cand in ippe_square(d.corners_px, mk.size_m, camera):
            seeds.append(cand.marker_in_camera * mk.in_rig.inverse())
    return seeds


def _stack(matched: Sequence[tuple[int, Detection]], rig: Rig, camera: PinholeCamera) -> tuple[F64, F64]:
    obj = np.concatenate([rig.corners_in_rig(i) for i, _ in matched])
    img = np.concatenate([d.corners_px for _, d in matched])
    ideal, _ = _ideal(img, camera)
    return obj, ideal


def _distinct(a: SE3, b: SE3, *, rot_tol_rad: float = math.radians(1.0), pos_tol_m: float = 0.01) -> bool:
    dr = a.rotation.T @ b.rotation
    ang = math.acos(max(-1.0, min(1.0, (float(np.trace(dr)) - 1.0) / 2.0)))
    return ang > rot_tol_rad or float(np.linalg.norm(a.translation - b.translation)) > pos_tol_m


def _project_jacobian(pc: F64, camera: PinholeCamera) -> tuple[F64, F64]:
    """Ideal pixels ``(M, 2)`` of optical-frame points ``(M, 3)`` and ``d(u, v)/d(point)`` ``(M, 2, 3)``."""
    k = camera.k
    fx, fy, cx, cy = k[0, 0], k[1, 1], k[0, 2], k[1, 2]
    x, y, z = pc[:, 0], pc[:, 1], pc[:, 2]
    iz = 1.0 / z
    uv = np.stack([fx * x * iz + cx, fy * y * iz + cy], axis=1)
    d = np.zeros((pc.shape[0], 2, 3))
    d[:, 0, 0] = fx * iz
    d[:, 0, 2] = -fx * x * iz * iz
    d[:, 1, 1] = fy * iz
    d[:, 1, 2] = -fy * y * iz * iz
    return uv, d


X = TypeVar("X")


def _levenberg_marquardt(
    x0: X,
    residual: Callable[[X], tuple[F64, F64]],
    retract: Callable[[X, F64], X | None],
    iterations: int,
) -> tuple[X, float, F64, bool]:
    """Levenberg-Marquardt with Marquardt's diagonal scaling.

    ``residual(x)`` gives the residual ``(M,)`` and its Jacobian ``(M, K)``;
    ``retract(x, step)`` applies a step ``(K,)`` or returns ``None`` for an
    invalid candidate (which only raises the damping). Returns the best ``x``,
    its cost (sum of squares), ``J^T J`` ``(K, K)`` there, and whether the
    iteration stopped on singular normal equations.
    """
    x = x0
    res, jac = residual(x)
    cost = float(res @ res)
    lam = 1e-3
    for _ in range(iterations):
        h = jac.T @ jac
        g = jac.T @ res
        try:
            step = np.asarray(-np.linalg.solve(h + lam * np.diag(np.diag(h) + 1e-12), g), dtype=np.float64)
        except np.linalg.LinAlgError:
            return x, cost, jac.T @ jac, True
        cand = retract(x, step)
        if cand is None:
            lam *= 10.0
            continue
        r2, j2 = residual(cand)
        c2 = float(r2 @ r2)
        if c2 < cost:
            converged = cost - c2 <= 1e-10 * cost + 1e-14
            x, res, jac, cost = cand, r2, j2, c2
            lam = max(lam / 10.0, 1e-9)
            if converged:
                break
        else:
            lam *= 10.0
            if lam > 1e6:
                break
    return x, cost, jac.T @ jac, False


def _refine_6dof(
    pose: SE3, obj: F64, img: F64, camera: PinholeCamera, iterations: int
) -> tuple[SE3, float, F64]:
    """Levenberg-Marquardt on ``rig_in_camera`` with left increments ``(w, dt)``
    (no rotation-vector singularity). Returns pose, cost (px^2) and ``J^T J`` ``(6, 6)``."""

    def residual(p: SE3) -> tuple[F64, F64]:
        rp = obj @ p.rotation.T
        pc = rp + p.translation
        uv, d = _project_jacobian(pc, camera)
        res = (uv - img).reshape(-1)
        skew = np.zeros((obj.shape[0], 3, 3))  # d(R p)/d(w) = -[R p]x
        skew[:, 0, 1], skew[:, 0, 2] = rp[:, 2], -rp[:, 1]
        skew[:, 1, 0], skew[:, 1, 2] = -rp[:, 2], rp[:, 0]
        skew[:, 2, 0], skew[:, 2, 1] = rp[:, 1], -rp[:, 0]
        jac = np.concatenate([np.einsum("mij,mjk->mik", d, skew), d], axis=2).reshape(-1, 6)
        return res, jac

    def retract(p: SE3, step: F64) -> SE3 | None:
        cand = SE3(_so3_exp(np.asarray(step[:3], dtype=np.float64)) @ p.rotation, p.translation + step[3:])
        return None if (cand.apply(obj)[:, 2] <= 1e-6).any() else cand  # behind the camera

    best, cost, info, _singular = _levenberg_marquardt(pose, residual, retract, iterations)
    return best, cost, info


def _minima(
    seeds: Sequence[SE3],
    refine: Callable[[SE3], tuple[SE3, float, F64] | None],
    *,
    obj: F64,
    img: F64,
    cam: PinholeCamera,
    max_solutions: int,
    max_refinements: int = 3,
) -> list[tuple[SE3, float, F64]]:
    """Refine seeds in order of their initial error, skipping seeds that start at an
    already-found minimum, until ``max_solutions`` distinct minima are found or
    ``max_refinements`` refinements are spent."""
    ranked = sorted(seeds, key=lambda p: _reproj_rms(cam, p, obj, img))
    found: list[tuple[SE3, float, F64]] = []
    spent = 0
    for seed in ranked:
        if len(found) >= max_solutions or spent >= max_refinements:
            break
        if any(not _distinct(seed, f[0]) for f in found):
            continue
        res = refine(seed)
        spent += 1
        if res is None or not math.isfinite(res[1]):
            continue
        if all(_distinct(res[0], f[0]) for f in found):
            found.append(res)
    found.sort(key=lambda f: f[1])
    return found


def solve_rig(
    detections: Sequence[Detection],
    rig: Rig,
    camera: PinholeCamera,
    *,
    max_seed_markers: int = 4,
    max_solutions: int = 2,
    iterations: int = 20,
) -> tuple[RigSolution, ...]:
    """6-DOF joint PnP over all detected rig markers: up to ``max_solutions``
    distinct minima, best first.

    The IPPE solutions of (up to ``max_seed_markers`` of) the detected markers
    are the seeds; in order of their error over all corners they are refined by
    Levenberg-Marquardt (left increments, no rotation-vector singularity).
    With one marker the two IPPE solutions are the minima. Returns ``()`` if
    no rig marker is detected.
    """
    matched = _matched(detections, rig)
    if not matched:
        return ()
    obj, img = _stack(matched, rig, camera)
    cam = camera.ideal()
    seeds = _seeds(matched, rig, camera, max_seed_markers)

    def refine(seed: SE3) -> tuple[SE3, float, F64] | None:
        if len(matched) == 1:
            return seed, _reproj_rms(cam, seed, obj, img), np.zeros((6, 6))
        pose, _cost, info = _refine_6dof(seed, obj, img, cam, iterations)
        return pose, _reproj_rms(cam, pose, obj, img), info

    return tuple(
        RigSolution(pose, rms, len(matched))
        for pose, rms, _ in _minima(seeds, refine, obj=obj, img=img, cam=cam, max_solutions=max_solutions)
    )


def _planar_residual(
    p: F64, obj: F64, img: F64, base_in_camera: SE3, camera: PinholeCamera
) -> tuple[F64, F64]:
    """Residuals ``(2M,)`` (px) and Jacobian ``(2M, 3)`` w.r.t. ``(x, y, yaw)`` of the rig in base."""
    c, s = math.cos(p[2]), math.sin(p[2])
    rp = obj @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # R(yaw) @ obj.T, transposed
    pb = rp + np.array([p[0], p[1], 0.0])
    rcb = base_in_camera.rotation
    pc = pb @ rcb.T + base_in_camera.translation
    x, y, z = pc[:, 0], pc[:, 1], pc[:, 2]
    k = camera.k
    fx, fy, cx, cy = k[0, 0], k[1, 1], k[0, 2], k[1, 2]
    u = fx * x / z + cx
    v = fy * y / z + cy
    res2 = np.empty((obj.shape[0], 2))
    res2[:, 0] = u - img[:, 0]
    res2[:, 1] = v - img[:, 1]
    res = res2.reshape(-1)
    # d(point in camera)/d(x, y, yaw): columns R_cb e_x, R_cb e_y, R_cb (e_z x R(yaw) p)
    m = obj.shape[0]
    g = np.empty((m, 3, 3))
    g[:, :, 0] = rcb[:, 0]
    g[:, :, 1] = rcb[:, 1]
    g[:, :, 2] = np.outer(-rp[:, 1], rcb[:, 0]) + np.outer(rp[:, 0], rcb[:, 1])
    iz = 1.0 / z
    jac = np.empty((m, 2, 3))
    jac[:, 0, :] = fx * (g[:, 0, :] - (x * iz)[:, None] * g[:, 2, :]) * iz[:, None]
    jac[:, 1, :] = fy * (g[:, 1, :] - (y * iz)[:, None] * g[:, 2, :]) * iz[:, None]
    return res, jac.reshape(-1, 3)


def _gauss_newton_planar(
    p0: F64, obj: F64, img: F64, *, base_in_camera: SE3, camera: PinholeCamera, iterations: int
) -> tuple[F64, float, F64] | None:
    def residual(q: F64) -> tuple[F64, F64]:
        return _planar_residual(q, obj, img, base_in_camera, camera)

    def retract(q: F64, step: F64) -> F64:
        out = q + step
        out[2] = wrap_angle(float(out[2]))
        return out

    p, cost, info, singular = _levenberg_marquardt(
        p0.astype(np.float64).copy(), residual, retract, iterations
    )
    return None if singular else (p, cost, info)


def solve_rig_planar(
    detections: Sequence[Detection],
    rig: Rig,
    camera: PinholeCamera,
    optical_in_base: SE3,
    *,
    max_seed_markers: int = 4,
    max_solutions: int = 2,
    iterations: int = 20,
) -> tuple[PlanarSolution, ...]:
    """3-DOF fit of the rig on the floor: ``rig_in_base`` = (x, y, yaw), the rig
    frame's z along base z (a dock stands on the robot's floor plane).

    ``optical_in_base`` is the calibrated camera mount. Every IPPE solution of
    the largest detected markers, projected to the floor, seeds a damped
    Gauss-Newton fit over all corners; distinct minima are returned best first.
    """
    matched = _matched(detections, rig)
    if not matched:
        return ()
    obj, img = _stack(matched, rig, camera)
    cam = camera.ideal()
    base_in_camera = optical_in_base.inverse()

    def refine(seed: SE3) -> tuple[SE3, float, F64] | None:
        p0 = se2_of(optical_in_base * seed).as_array()
        fit = _gauss_newton_planar(
            p0, obj, img, base_in_camera=base_in_camera, camera=cam, iterations=iterations
        )
        if fit is None:
            return None
        p, cost, info = fit
        pose = base_in_camera * se3_of(SE2(float(p[0]), float(p[1]), float(p[2])))
        if (pose.apply(obj)[:, 2] <= 1e-6).any():
            return None
        return pose, math.sqrt(cost / obj.shape[0]), info

    minima = _minima(
        _seeds(matched, rig, camera, max_seed_markers),
        refine,
        obj=obj,
        img=img,
        cam=cam,
        max_solutions=max_solutions,
    )
    return tuple(
        PlanarSolution(se2_of(optical_in_base * pose), pose, rms, info, len(matched))
        for pose, rms, info in minima
    )


def planar_information(
    detections: Sequence[Detection], rig: Rig, camera: PinholeCamera, optical_in_base: SE3, rig_in_base: SE2
) -> tuple[F64, float, int]:
    """``J^T J`` ``(3, 3)`` of the planar fit at ``rig_in_base``, its RMS error (px) and the
    number of corners used (for covariances of any pose, e.g. a 6-DOF one projected to the floor)."""
    matched = _matched(detections, rig)
    if not matched:
        return np.zeros((3, 3)), math.inf, 0
    obj, img = _stack(matched, rig, camera)
    res, jac = _planar_residual(rig_in_base.as_array(), obj, img, optical_in_base.inverse(), camera.ideal())
    return jac.T @ jac, math.sqrt(float(res @ res) / obj.shape[0]), int(obj.shape[0])
