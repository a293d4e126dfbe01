"""Corner accuracy of marker detectors, and contact accuracy of dock designs, on rendered frames.

For robot poses in front of a dock, the simulator renders the onboard camera
(with the scenario's pixel noise); the true marker corners are the dock's
marker corners (scenario geometry) projected with the true camera pose
(:meth:`Simulator.camera_optical_in_map`) and the exact intrinsics. Every
detector sees the same frames. Reported per detector and distance band:
detection rate, corner error ``|detected - true|`` (px), the mean inward
bias (px, positive = toward the marker centre) and the apparent scale error
(%, positive = marker looks larger), and the full-frame detection time.
:func:`run_dock_design_study` compares candidate dock marker layouts by their
per-frame (unfiltered) contact error; it chose the default ``aruco_vee3_v1``.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from amrdock.config.scenario import MarkerSpec, Scenario
from amrdock.description import load_robot
from amrdock.errors import AmrdockError
from amrdock.eval.stats import distribution
from amrdock.geometry.se2 import SE2
from amrdock.geometry.se3 import SE3
from amrdock.messages import Image
from amrdock.perception.board import CharucoTarget, fit_residuals, read_opencv_calibration
from amrdock.perception.camera import PinholeCamera
from amrdock.perception.detector import (
    MarkerDetector,
    for_camera,
    make_detector,
    to_gray,
)
from amrdock.perception.dock_pose import DockPoseEstimator
from amrdock.perception.docks import dock_database_from_scenario
from amrdock.perception.image_ops import read_gray
from amrdock.perception.pose import marker_object_points
from amrdock.sim.sensors import CameraSensor
from amrdock.sim.session import make_session
from amrdock.sim.simulator import SimOptions

__all__ = [
    "CANDIDATE_DOCKS",
    "DEFAULT_METHODS",
    "CornerFrame",
    "comparison_dictionaries",
    "dataset_missing",
    "render_frames",
    "run_corner_comparison",
    "run_corner_comparison_trial",
    "run_corner_study",
    "run_dataset_study",
    "run_dock_design_study",
    "run_dock_design_trial",
    "true_corners",
    "with_dictionary",
]

F64 = NDArray[np.float64]

DEFAULT_METHODS: tuple[str, ...] = (
    "opencv_none",
    "opencv_subpix",
    "opencv_contour",
    "opencv_apriltag",
    "apriltag3",
    "opencv_edge",
)


@dataclass(frozen=True, slots=True)
class CornerFrame:
    """One rendered frame: grey image, the true base and camera poses (map) and the true
    corners by marker id."""

    gray: NDArray[np.uint8]
    base_in_map: SE2
    camera_in_map: SE3
    distance_m: float  # camera to the dock's first marker
    corners_true: Mapping[int, F64]  # id -> (4, 2) px, only markers fully inside the image
    published: PinholeCamera | None = None  # the CameraInfo the stack sees (calibrated)


def true_corners(scenario: Scenario, camera_in_map: SE3, camera: PinholeCamera) -> dict[int, F64]:
    """True corners ``(4, 2)`` (px) of every marker of the first dock that faces the camera
    and lies fully inside the image (4 px margin)."""
    dock = scenario.docks[0]
    dtype = scenario.dock_types[dock.type]
    d = dock.pose_se2
    dock3 = SE3.from_xyz_rpy((d.x, d.y, 0.0), (0.0, 0.0, d.yaw))
    out: dict[int, F64] = {}
    cam_inv = camera_in_map.inverse()
    for mk in dtype.markers:
        in_cam = cam_inv * dock3 * mk.in_dock
        if in_cam.translation[2] <= 0.05 or (in_cam.rotation[:, 2] @ in_cam.translation) >= 0.0:
            continue  # behind the camera or seen from the back
        uv = camera.project(in_cam.apply(marker_object_points(mk.size_m)))
        margin = 4.0
        if (
            (uv[:, 0] >= margin).all()
            and (uv[:, 0] <= camera.width - 1 - margin).all()
            and (uv[:, 1] >= margin).all()
            and (uv[:, 1] <= camera.height - 1 - margin).all()
        ):
            out[mk.id] = uv
    return out


def study_poses(scenario: Scenario, rng: np.random.Generator, n: int) -> list[SE2]:
    """``n`` base poses 0.25-2.5 m behind the contact, up to 20 deg off the dock axis,
    yawed at the dock's markers within +-3 deg."""
    contact = scenario.contact_in_map()
    dock = scenario.docks[0].pose_se2
    poses: list[SE2] = []
    for _ in range(n):
        s = float(rng.uniform(0.25, 2.5))
        ang = math.radians(float(rng.uniform(-20.0, 20.0)))
        p = contact * SE2(-s * math.cos(ang), s * math.sin(ang), 0.0)
        # face the dock origin (the markers) from here
        yaw = math.atan2(dock.y - p.y, dock.x - p.x) + math.radians(float(rng.uniform(-3.0, 3.0)))
        poses.append(SE2(p.x, p.y, yaw))
    return poses


def session_cameras(sensor: CameraSensor) -> tuple[PinholeCamera, PinholeCamera]:
    """``(truth, published)``: the simulated camera's true lens and the calibrated camera its
    ``/camera/camera_info`` publishes."""
    spec = sensor.spec
    return (
        PinholeCamera(sensor.true_k, sensor.true_d, spec.width, spec.height),
        PinholeCamera(sensor.calibrated_k, sensor.calibrated_d, spec.width, spec.height),
    )


def render_frames(scenario: Scenario, poses: Sequence[SE2], *, seed: int) -> list[CornerFrame]:
    """Render one noisy camera frame per base pose (static robot, scenario camera noise)."""
    session = make_session(scenario, seed=seed, options=SimOptions(camera=True, start_pose=poses[0]))
    images: list[Image] = []
    session.bus.subscribe("/camera/image_raw", images.append)  # type: ignore[arg-type]
    assert session.camera is not None
    cam, published = session_cameras(session.camera)
    dtype = scenario.dock_types[scenario.docks[0].type]
    d = scenario.docks[0].pose_se2
    m0 = SE3.from_xyz_rpy((d.x, d.y, 0.0), (0.0, 0.0, d.yaw)) * dtype.markers[0].in_dock
    frames: list[CornerFrame] = []
    try:
        for pose in poses:
            session.sim.set_pose(pose)
            session.camera.tick(session.sim.now_ns)
            cam_in_map = session.sim.camera_optical_in_map()
            dist = float(np.linalg.norm(m0.translation - cam_in_map.translation))
            frames.append(
                CornerFrame(
                    to_gray(images[-1].data),
                    pose,
                    cam_in_map,
                    dist,
                    true_corners(scenario, cam_in_map, cam),
                    published,
                )
            )
    finally:
        session.close()
    return frames


def _rig_fit(scenario: Scenario, corners: Mapping[int, F64], frame: CornerFrame) -> F64 | None:
    """Residuals (px) of the dock's markers fitted as one rigid body (6 DOF, the published
    camera) to ``corners`` (id -> ``(4, 2)``); ``None`` below 2 markers (the real-photo
    figure's definition, :func:`run_dataset_study`)."""
    if len(corners) < 2 or frame.published is None:
        return None
    dtype = scenario.dock_types[scenario.docks[0].type]
    obj = {mk.id: mk.in_dock.apply(marker_object_points(mk.size_m)) for mk in dtype.markers}
    ids = [i for i in corners if i in obj]
    if len(ids) < 2:
        return None
    res, _, _ = fit_residuals(
        np.concatenate([obj[i] for i in ids]), np.concatenate([corners[i] for i in ids]), frame.published
    )
    return res


def _within_band(fit: Sequence[tuple[float, F64]], lo: float, hi: float) -> F64:
    sel = [r for dist, r in fit if lo <= dist < hi]
    return np.concatenate(sel) if sel else np.zeros(0)


def _corner_stats(det: F64, true: F64) -> tuple[F64, float, float]:
    err = det - true
    c = true.mean(axis=0)
    radial_out = (true - c) / np.linalg.norm(true - c, axis=1, keepdims=True)
    inward = -float(np.mean(np.sum(err * radial_out, axis=1)))
    scale = float(
        np.linalg.norm(det - det.mean(axis=0), axis=1).mean() / np.linalg.norm(true - c, axis=1).mean()
    )
    return np.linalg.norm(err, axis=1), inward, 100.0 * (scale - 1.0)


def run_corner_study(
    scenario: Scenario,
    *,
    methods: Mapping[str, Callable[[str], MarkerDetector]] | Sequence[str] = DEFAULT_METHODS,
    frames: int = 60,
    seed: int = 0,
    bands_m: Sequence[tuple[float, float]] = ((0.0, 1.2), (1.2, 2.2), (2.2, 4.0)),
    progress: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Rows keyed by ``method`` and ``condition`` (distance band, camera to marker, plus ``all``)."""
    rng = np.random.default_rng(seed)
    rendered = render_frames(scenario, study_poses(scenario, rng, frames), seed=seed)
    dictionary = scenario.dock_types[scenario.docks[0].type].markers[0].dictionary
    factories: dict[str, Callable[[str], MarkerDetector]] = (
        dict(methods) if isinstance(methods, Mapping) else {m: partial(make_detector, m) for m in methods}
    )
    rows: list[dict[str, Any]] = []
    for name, factory in factories.items():
        try:
            detector = factory(dictionary)
        except AmrdockError as exc:  # a method that cannot read this dictionary is reported, not fatal
            rows.append({"method": name, "condition": "all", "error": str(exc)})
            continue
        if rendered[0].published is not None:
            detector = for_camera(detector, rendered[0].published)  # what the stack runs
        per: list[tuple[float, F64, float, float]] = []  # distance, |err| (4,), inward, scale
        fit: list[tuple[float, F64]] = []  # distance, rig-fit residuals (4 M,)
        expected = 0
        found = 0
        times: list[float] = []
        for fr in rendered:
            t0 = time.perf_counter()
            dets = detector.detect(fr.gray)
            times.append(1e3 * (time.perf_counter() - t0))
            byid = {d.marker_id: d for d in dets}
            for mid, true in fr.corners_true.items():
                expected += 1
                if mid in byid:
                    found += 1
                    e, inward, scale = _corner_stats(byid[mid].corners_px, true)
                    per.append((fr.distance_m, e, inward, scale))
            res = _rig_fit(scenario, {m: byid[m].corners_px for m in fr.corners_true if m in byid}, fr)
            if res is not None:
                fit.append((fr.distance_m, res))
        for label, (lo, hi) in [
            ("all", (0.0, math.inf)),
            *((f"{a:.1f}-{b:.1f}m", (a, b)) for a, b in bands_m),
        ]:
            sel = [p for p in per if lo <= p[0] < hi]
            n_true = sum(len(fr.corners_true) for fr in rendered if lo <= fr.distance_m < hi)
            rows.append(
                {
                    "method": name,
                    "condition": label,
                    "markers": n_true,
                    "detect_rate": (len(sel) / n_true) if n_true else float("nan"),
                    "corner_err_px": distribution(np.concatenate([p[1] for p in sel]) if sel else []),
                    "fit_residual_px": distribution(_within_band(fit, lo, hi)),
                    "inward_bias_px": float(np.mean([p[2] for p in sel])) if sel else float("nan"),
                    "scale_err_pct": distribution([p[3] for p in sel], absolute=False),
                    **({"detect_full_ms": distribution(times)} if label == "all" else {}),
                }
            )
        if progress is not None:
            progress(f"{name}: {found}/{expected} markers")
    return rows


# ----------------------------------------------------------------------------- real photos
DATASET_PHOTOS: tuple[str, ...] = (
    "calib_images/img_00.jpg",
    "calib_images/img_01.jpg",  # = detection/choriginal.jpg (byte-identical, counted once)
    "calib_images/img_02.jpg",
    "calib_images/img_03.jpg",
    "detection/chocclusion_original.jpg",
)
DATASET_CALIBRATION = "params/tutorial_camera_charuco.yml"


def dataset_missing(root: str | Path) -> str | None:
    """Why the ChArUco photo set at ``root`` (``../shared/testdata/opencv_aruco_charuco``)
    cannot be used, or ``None`` if every file :func:`run_dataset_study` reads is there."""
    base = Path(root)
    need = [*DATASET_PHOTOS, DATASET_CALIBRATION, "board_geometry.json"]
    missing = [f for f in need if not (base / f).is_file()]
    if missing:
        return f"no ChArUco photo set at {base} (missing {', '.join(missing)})"
    return None


def _dataset_target(root: Path) -> CharucoTarget:
    geometry = json.loads((root / "board_geometry.json").read_text(encoding="utf-8"))
    g = next(v for k, v in geometry.items() if k.startswith("calib_images"))
    return CharucoTarget(
        (int(g["squares_x"]), int(g["squares_y"])),
        float(g["square_length_m"]),
        float(g["marker_length_m"]),
        str(g["dictionary"]),
    )


def run_dataset_study(root: str | Path, *, methods: Sequence[str] = DEFAULT_METHODS) -> list[dict[str, Any]]:
    """Marker corner residuals on real photos of a ChArUco board (condition ``dataset``).

    On each photo of :data:`DATASET_PHOTOS` (OpenCV's ChArUco calibration photos,
    640x480, board 0.41-0.46 m away, 2 cm markers of 6x6 bits, about 22 px) every
    detector finds the markers; the board (known geometry) is fitted as one rigid
    body to all detected marker corners through the shipped calibration
    (:data:`DATASET_CALIBRATION`, distortion included), and the residual of each
    corner is its distance from the fitted board's reprojection. The same for the
    board's chessboard (inner) corners from OpenCV's ChArUco detector (subpixel
    X-corners), method ``chessboard``. Rows keyed by ``method`` with ``condition``
    ``dataset``; ``ratio_p50`` is the marker residual p50 over the chessboard's.
    The residual is the corner error that no rigid pose explains (a fit absorbs a
    few of the 4 M x 2 degrees of freedom, and it also contains calibration error).

    Raises:
        AmrdockError: the photo set is incomplete (:func:`dataset_missing`).
    """
    base = Path(root)
    why = dataset_missing(base)
    if why is not None:
        raise AmrdockError(why)
    target = _dataset_target(base)
    camera = read_opencv_calibration(base / DATASET_CALIBRATION)
    grays = [read_gray(base / f) for f in DATASET_PHOTOS]
    chess: list[F64] = []
    for g in grays:
        r = target.fit_chessboard(target.chessboard_corners(g, camera), camera)
        if r is not None:
            chess.append(r)
    chess_all = np.concatenate(chess) if chess else np.zeros(0)
    chess_p50 = float(np.median(chess_all)) if chess_all.size else math.nan
    common = {"condition": "dataset", "dictionary": target.dictionary, "photos": len(grays)}
    rows: list[dict[str, Any]] = [
        {
            "method": "chessboard",
            **common,
            "corners": int(chess_all.size),
            "fit_residual_px": distribution(chess_all),
            "ratio_p50": 1.0,
        }
    ]
    for name in methods:
        try:
            det = for_camera(make_detector(name, target.dictionary), camera)
        except AmrdockError as exc:  # e.g. AprilTag 3 cannot read an ArUco dictionary
            rows.append({"method": name, **common, "error": str(exc)})
            continue
        res: list[F64] = []
        markers = 0
        times: list[float] = []
        for g in grays:
            t0 = time.perf_counter()
            dets = det.detect(g)
            times.append(1e3 * (time.perf_counter() - t0))
            fitted = target.fit_markers({d.marker_id: d.corners_px for d in dets}, camera)
            if fitted is not None:
                res.append(fitted[0])
                markers += fitted[1]
        allr = np.concatenate(res) if res else np.zeros(0)
        p50 = float(np.median(allr)) if allr.size else math.nan
        rows.append(
            {
                "method": name,
                **common,
                "markers": markers,
                "corners": int(allr.size),
                "fit_residual_px": distribution(allr),
                "ratio_p50": p50 / chess_p50 if chess_p50 > 0 else math.nan,
                "detect_full_ms": distribution(times),
            }
        )
    return rows


# ----------------------------------------------------------------------------- dock designs
def with_dictionary(scenario: Scenario, dictionary: str) -> Scenario:
    """``scenario`` with every dock marker printed from ``dictionary`` (same ids, sizes, poses)."""
    types = {
        name: replace(dt, markers=tuple(replace(m, dictionary=dictionary) for m in dt.markers))
        for name, dt in scenario.dock_types.items()
    }
    return replace(scenario, dock_types=types)


def comparison_dictionaries(scenario: Scenario) -> tuple[str, ...]:
    """The trials of :func:`run_corner_comparison`, in order: the scenario's own marker
    dictionary, then AprilTag 36h11 (once if they are the same)."""
    own = scenario.dock_types[scenario.docks[0].type].markers[0].dictionary
    return tuple(dict.fromkeys((own, "DICT_APRILTAG_36h11")))


def run_corner_comparison_trial(
    scenario: Scenario,
    dictionary: str,
    *,
    frames: int = 60,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """:func:`run_corner_study` with the markers printed from ``dictionary``; its rows with a
    ``dictionary`` field (methods that cannot read it are left out)."""
    own = scenario.dock_types[scenario.docks[0].type].markers[0].dictionary
    sc = scenario if dictionary == own else with_dictionary(scenario, dictionary)
    rows = run_corner_study(sc, frames=frames, seed=seed, progress=progress)
    return [{"dictionary": dictionary, **row} for row in rows if "error" not in row]


def run_corner_comparison(
    scenario: Scenario, *, frames: int = 60, seed: int = 0, progress: Callable[[str], None] | None = None
) -> list[dict[str, Any]]:
    """:func:`run_corner_study` on the scenario's own markers and again with the markers
    printed as AprilTag 36h11 (so that AprilTag 3 competes on the same poses); every row
    gets a ``dictionary`` field. One trial per dictionary (:func:`comparison_dictionaries`)."""
    rows: list[dict[str, Any]] = []
    for dictionary in comparison_dictionaries(scenario):
        rows.extend(
            run_corner_comparison_trial(scenario, dictionary, frames=frames, seed=seed, progress=progress)
        )
    return rows


def _marker(mid: int, size_m: float, y_m: float, wing_deg: float = 0.0, quiet_m: float = 0.03) -> MarkerSpec:
    """A DICT_5X5_250 marker at height 0.35 m, ``y_m`` across the dock, turned ``wing_deg``
    toward the dock axis with its inner edge on the backboard face."""
    cells = 7
    half = size_m / 2 + math.ceil(quiet_m / (size_m / cells) - 1e-9) * size_m / cells
    x = 0.002 + half * abs(math.sin(math.radians(wing_deg)))
    yaw = 90.0 - math.copysign(wing_deg, y_m) if y_m else 90.0
    return MarkerSpec(
        id=mid,
        dictionary="DICT_5X5_250",
        size_m=size_m,
        quiet_zone_m=quiet_m,
        xyz=(x, y_m, 0.35),
        rpy_deg=(90.0, 0.0, yaw),
    )


CANDIDATE_DOCKS: dict[str, tuple[MarkerSpec, ...]] = {
    "single_0.15 (thesis)": (_marker(7, 0.15, 0.0),),
    "single_0.25": (_marker(7, 0.25, 0.0),),
    "board3_0.15 coplanar": (_marker(7, 0.15, 0.0), _marker(8, 0.15, 0.25), _marker(9, 0.15, -0.25)),
    "board3_0.20 coplanar": (_marker(7, 0.2, 0.0), _marker(8, 0.2, 0.3), _marker(9, 0.2, -0.3)),
    "vee2_0.15 30deg": (_marker(8, 0.15, 0.2, 30), _marker(9, 0.15, -0.2, 30)),
    "vee2_0.20 45deg": (_marker(8, 0.2, 0.17, 45), _marker(9, 0.2, -0.17, 45)),
    "vee3_0.15 30deg": (_marker(7, 0.15, 0.0), _marker(8, 0.15, 0.28, 30), _marker(9, 0.15, -0.28, 30)),
    "vee3_0.15 45deg": (_marker(7, 0.15, 0.0), _marker(8, 0.15, 0.27, 45), _marker(9, 0.15, -0.27, 45)),
    "vee3_0.15 60deg": (_marker(7, 0.15, 0.0), _marker(8, 0.15, 0.27, 60), _marker(9, 0.15, -0.27, 60)),
    "vee3_0.18 45deg (default)": (
        _marker(7, 0.18, 0.0),
        _marker(8, 0.18, 0.32, 45),
        _marker(9, 0.18, -0.32, 45),
    ),
}


def run_dock_design_trial(
    base: Scenario,
    name: str,
    markers: tuple[MarkerSpec, ...],
    *,
    frames: int = 60,
    seed: int = 0,
    detector: str = "opencv_edge",
) -> list[dict[str, Any]]:
    """The ``static`` and ``moving`` rows of one dock design (:func:`run_dock_design_study`)."""
    robot = load_robot(base.robot)
    spec = robot.camera
    cam = PinholeCamera(spec.camera_matrix(), np.zeros(5), spec.width, spec.height)
    rows: list[dict[str, Any]] = []
    dtype = replace(base.dock_types[base.docks[0].type], markers=markers)
    sc = replace(base, dock_types={"candidate": dtype}, docks=(replace(base.docks[0], type="candidate"),))
    rig = dock_database_from_scenario(sc).dock(sc.docks[0].id)[1].rig()
    est = DockPoseEstimator(rig, cam, spec.optical_in_base)
    det = make_detector(detector, markers[0].dictionary)
    rng = np.random.default_rng(seed)
    contact = sc.contact_in_map()
    stage = sc.staging_in_map()
    static = []
    for _ in range(frames):
        dx, dy = (float(v) for v in rng.uniform(-0.02, 0.02, 2))
        static.append(stage * SE2(dx, dy, math.radians(float(rng.uniform(-1.0, 1.0)))))
    moving = []
    for s in np.linspace(1.0, 2.5, frames):
        p = contact * SE2(-s * math.cos(math.radians(10.0)), s * math.sin(math.radians(10.0)), 0.0)
        moving.append(SE2(p.x, p.y, math.pi + math.radians(float(rng.uniform(-2.0, 2.0)))))
    for condition, poses in (("static", static), ("moving", moving)):
        pos, yaw, times = [], [], []
        for fr in render_frames(sc, poses, seed=seed + 1):
            t0 = time.perf_counter()
            cands = est.measure(det.detect(fr.gray), fr.base_in_map)
            times.append(1e3 * (time.perf_counter() - t0))
            if not cands:
                pos.append(math.inf)
                yaw.append(math.inf)
                continue
            err = contact.inverse() * SE2.from_array(cands[0].z)
            pos.append(1e3 * math.hypot(err.x, err.y))
            yaw.append(math.degrees(err.yaw))
        rows.append(
            {
                "dock": name,
                "condition": condition,
                "markers": len(markers),
                "detect_rate": float(np.mean(np.isfinite(pos))),
                "dock_pos_err_mm": distribution(pos),
                "dock_yaw_err_deg": distribution(yaw),
                "flips": int(np.sum(np.abs(np.asarray(yaw)) > 5.0)),
                "frame_ms": distribution(times),
            }
        )
    return rows


def run_dock_design_study(
    base: Scenario,
    *,
    designs: Mapping[str, tuple[MarkerSpec, ...]] = CANDIDATE_DOCKS,
    frames: int = 60,
    seed: int = 0,
    detector: str = "opencv_edge",
) -> list[dict[str, Any]]:
    """Per-frame (unfiltered) contact error of each dock design, rows keyed by ``dock`` and
    ``condition``: ``static`` (staging pose jittered by 2 cm / 1 deg) and ``moving`` (the
    markers bench's line, 1-2.5 m at 10 deg, as static frames). Planar joint fit of all
    detected markers, the lowest-error solution (no temporal help: flips count). One trial
    per design (:func:`run_dock_design_trial`)."""
    rows: list[dict[str, Any]] = []
    for name, markers in designs.items():
        rows.extend(run_dock_design_trial(base, name, markers, frames=frames, seed=seed, detector=detector))
    return rows
