"""Localization on real data: a CARMEN log, a nav2 map and (optionally) reference poses.

``amrdock localize --carmen LOG --map MAP.yaml --json OUT`` calls
:func:`localize_carmen`: the raw log's odometry (the ``odom -> base`` pose of
every laser record) and its scans drive AMCL or the scan matcher on the map;
with a corrected (SLAM) log as ``reference`` the estimates are compared with
its poses. Frames: the log's world frame is ``map``; the raw odometry frame is
``odom``; the laser is at its logged offset in the robot frame.

:func:`build_reference_map` makes a fair map for that test: it ray-casts only
a subset of the reference scans (e.g. the even ones) at their reference poses,
and :func:`run_csail_experiment` runs the whole protocol on the MIT CSAIL data
(map from the even reference scans, localization with every raw scan that was
not used for the map, agreement measured at the odd reference scans).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence, Set
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from amrdock.config._validate import read_builtin_or_file
from amrdock.errors import ConfigError
from amrdock.eval.stats import distribution
from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.localization import (
    LOCALIZERS,
    AmclParams,
    Localizer,
    NeoLocalizationParams,
    Observation,
)
from amrdock.localization.calibrate import (
    Calibration,
    ParamWarning,
    calibrate_log,
    check_min_score,
    check_params,
    param_overrides,
)
from amrdock.localization.carmen import CarmenLog, LaserRecord, match_scans, read_carmen
from amrdock.localization.params import LaserModelType, RobotModelType
from amrdock.maps.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from amrdock.maps.io import load_map, save_map
from amrdock.stack.config import load_stack_config

__all__ = [
    "CSAIL_AMCL_OVERRIDES",
    "CSAIL_NEO_OVERRIDES",
    "RunCalibration",
    "build_reference_map",
    "calibrate_run",
    "csail_params",
    "csail_rows",
    "estimate_odom_time_offset",
    "localize_carmen",
    "odometry_at",
    "run_csail_bench",
    "run_csail_experiment",
    "run_csail_trial",
    "start_score",
    "write_params_file",
]

F64 = NDArray[np.float64]
_NODE = {"amcl": "amcl", "scan_matcher": "neo_localization2_node"}

# Parameters for the MIT CSAIL log (a B21: differential drive, SICK LMS at 5 Hz, odometry
# off by ~6 % in distance and ~0.06 rad per metre, per the dataset README). The thesis's
# defaults are for amr-v1 in simulation; these are the changes, everything else default.
CSAIL_AMCL_OVERRIDES: dict[str, Any] = {
    "robot_model_type": RobotModelType.DIFFERENTIAL,
    "alpha1": 0.05,  # rot <- rot (nav2 variance units: std = sqrt(a) |motion|)
    "alpha2": 0.01,
    "alpha3": 0.01,
    "alpha4": 0.01,
    "alpha5": 0.0,
    "laser_model_type": LaserModelType.LIKELIHOOD_FIELD_PROB,
    "sigma_hit": 0.1,
    "z_hit": 0.8,
    "z_rand": 0.2,
    "field_interpolation": True,
    "update_min_d": 0.1,
    "update_min_a": 0.05,
    "laser_min_range": 0.1,
    "laser_max_range": 30.0,
}
CSAIL_NEO_OVERRIDES: dict[str, Any] = {
    "min_score": 0.1,  # scores of a real map built from other scans stay near 0.2
    "odometry_std_xy": 0.06,
    "odometry_std_yaw": 0.2,
    "min_sample_std_xy": 0.05,
    "min_sample_std_yaw": 0.05,
    "max_sample_std_xy": 0.2,
    "max_sample_std_yaw": 0.2,
}


def csail_params(localizer: str) -> AmclParams | NeoLocalizationParams:
    """The node parameters used for the MIT CSAIL log (defaults + the overrides above)."""
    if localizer == "amcl":
        return replace(AmclParams(), **CSAIL_AMCL_OVERRIDES)
    return replace(NeoLocalizationParams(), **CSAIL_NEO_OVERRIDES)


def build_reference_map(
    scans: Sequence[LaserRecord],
    *,
    resolution_m: float = 0.05,
    max_range_m: float = 40.0,
    margin_m: float = 2.0,
    occupied_ratio: float = 0.25,
) -> OccupancyGrid:
    """Occupancy grid from laser records at their logged (reference) ``laser_pose``.

    Every beam with a return below ``max_range_m`` marks its endpoint cell as
    hit and the cells it passes (sampled every half cell, stopping one cell
    short of the endpoint) as missed; no-return beams are ignored. A cell is
    ``OCCUPIED`` when ``hits / (hits + misses) >= occupied_ratio``, ``FREE``
    when it was only passed, ``UNKNOWN`` otherwise.
    """
    if not scans:
        raise ConfigError("<map>", "scans", "no scans to build a map from")
    ends: list[F64] = []
    origins: list[F64] = []
    for s in scans:
        b = s.beams()
        ok = b.valid(0.0, min(max_range_m, b.range_max))
        world = s.laser_pose.apply(
            b.endpoints_in_base(ok) - np.array([b.sensor_in_base.x, b.sensor_in_base.y])
        )
        ends.append(world)
        origins.append(np.repeat(np.array([[s.laser_pose.x, s.laser_pose.y]]), world.shape[0], axis=0))
    e = np.concatenate(ends)
    o = np.concatenate(origins)
    lo = np.minimum(e.min(axis=0), o.min(axis=0)) - margin_m
    hi = np.maximum(e.max(axis=0), o.max(axis=0)) + margin_m
    lo = np.floor(lo / resolution_m) * resolution_m
    cols = math.ceil((hi[0] - lo[0]) / resolution_m)
    rows = math.ceil((hi[1] - lo[1]) / resolution_m)
    hits = np.zeros(rows * cols, dtype=np.int64)
    miss = np.zeros(rows * cols, dtype=np.int64)

    def flat(xy: F64) -> NDArray[np.int64]:
        c = np.floor((xy[:, 0] - lo[0]) / resolution_m).astype(np.int64)
        r = np.floor((xy[:, 1] - lo[1]) / resolution_m).astype(np.int64)
        return np.asarray(r * cols + c, dtype=np.int64)

    step = resolution_m / 2.0
    for s_end, s_org in zip(ends, origins, strict=True):
        if s_end.shape[0] == 0:
            continue
        d = s_end - s_org
        length = np.hypot(d[:, 0], d[:, 1])
        n = np.maximum(0, np.floor((length - resolution_m) / step)).astype(np.int64)
        beam = np.repeat(np.arange(length.size), n)
        k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
        t = (k + 0.5) * step / np.maximum(length[beam], 1e-9)
        pts = s_org[beam] + d[beam] * t[:, None]
        miss += np.bincount(np.unique(flat(pts)), minlength=rows * cols)
        hits += np.bincount(flat(s_end), minlength=rows * cols)
    data = np.full(rows * cols, UNKNOWN, dtype=np.int8)
    data[miss > 0] = FREE
    data[(hits > 0) & (hits >= occupied_ratio * (hits + miss))] = OCCUPIED
    return OccupancyGrid(data.reshape(rows, cols), resolution_m, (float(lo[0]), float(lo[1])))


def odometry_at(lasers: Sequence[LaserRecord], offset_s: float) -> list[SE2]:
    """The odometry pose of every laser record re-sampled at ``stamp + offset_s``
    (linear interpolation of x, y and unwrapped yaw over the records' own poses)."""
    if not lasers:
        return []
    t = np.array([r.stamp_s for r in lasers])
    x = np.array([r.odom_pose.x for r in lasers])
    y = np.array([r.odom_pose.y for r in lasers])
    th = np.unwrap(np.array([r.odom_pose.yaw for r in lasers]))
    q = t + offset_s
    xi, yi, ti = np.interp(q, t, x), np.interp(q, t, y), np.interp(q, t, th)
    return [SE2(float(a), float(b), wrap_angle(float(c))) for a, b, c in zip(xi, yi, ti, strict=True)]


def estimate_odom_time_offset(
    raw: CarmenLog,
    reference: CarmenLog,
    reference_indices: Sequence[int],
    *,
    search_s: tuple[float, float] = (-0.5, 0.5),
    step_s: float = 0.01,
) -> float:
    """Time offset (s) to add to the laser stamps to read the odometry that matches the scans.

    Minimizes the median disagreement between the odometry's heading change and the
    reference's between consecutive ``reference_indices`` (use the scans that built the
    map, so that the evaluation scans stay unseen). Raw CARMEN logs often carry a
    latency between the laser and the odometry interpolated into its records.
    """
    pairs = match_scans(raw.lasers, reference.lasers)
    idx = [i for i in reference_indices if pairs[i] >= 0]
    if len(idx) < 3:
        return 0.0
    t = np.array([r.stamp_s for r in raw.lasers])
    th = np.unwrap(np.array([r.odom_pose.yaw for r in raw.lasers]))
    tm = t[[pairs[i] for i in idx]]
    rth = np.unwrap(np.array([reference.lasers[i].laser_pose.yaw for i in idx]))
    best, best_err = 0.0, math.inf
    for d in np.arange(search_s[0], search_s[1] + 0.5 * step_s, step_s):
        o = np.interp(tm + d, t, th)
        err = (np.diff(o) - np.diff(rth) + math.pi) % (2.0 * math.pi) - math.pi
        e = float(np.median(np.abs(err)))
        if e < best_err:
            best, best_err = float(d), e
    return round(best, 6)


def start_score(
    log: CarmenLog,
    grid: OccupancyGrid,
    params: NeoLocalizationParams,
    initial_pose: SE2,
    *,
    first_index: int = 0,
    scans: int = 5,
    initial_std: tuple[float, float] = (0.05, math.radians(2.0)),
) -> float:
    """The median match score of the scan matcher (``params`` with ``min_score`` 0, so that
    every match counts) over the first ``scans`` scans of ``log`` from ``first_index``,
    started at ``initial_pose`` (base in ``map``): what a correctly localized scan scores
    on this map, for :func:`~amrdock.localization.calibrate.check_min_score`. ``nan``
    when no update ran."""
    loc = LOCALIZERS["scan_matcher"](grid, replace(params, min_score=0.0), np.random.default_rng(0))
    cov = np.diag([initial_std[0] ** 2, initial_std[0] ** 2, initial_std[1] ** 2])
    loc.set_initial_pose(initial_pose, cov)
    scores: list[float] = []
    for rec in log.lasers[first_index:]:
        est = loc.update(Observation(rec.stamp_s, (rec.beams(),)), rec.odom_pose)
        if est is not None:
            scores.append(float(est.info["score"]))
        if len(scores) >= scans:
            break
    return float(np.median(scores)) if scores else math.nan


@dataclass(frozen=True, slots=True)
class RunCalibration:
    """What ``amrdock localize`` measured on a log before localizing: the odometry
    calibration, the scan matcher's score at the initial pose (``nan`` without one), the
    warnings for the configured parameters and the parameter changes that fit the log."""

    calibration: Calibration
    start_score: float
    warnings: tuple[ParamWarning, ...]
    overrides: dict[str, dict[str, float | bool]]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "calibration": self.calibration.as_dict(),
            "start_score": None if math.isnan(self.start_score) else self.start_score,
            "warnings": [w.message for w in self.warnings],
            "fitted_params": self.overrides,
        }


def calibrate_run(
    log: str | Path | CarmenLog,
    *,
    map_yaml: str | Path | OccupancyGrid | None = None,
    reference: str | Path | CarmenLog | None = None,
    params_file: str | Path | None = None,
    odom_time_offset_s: float = 0.0,
    seed: int = 0,
) -> RunCalibration:
    """Calibrate the odometry of ``log`` (:func:`~amrdock.localization.calibrate.calibrate_log`)
    and check the parameters of ``params_file`` (both localizers) and the latency
    compensation ``odom_time_offset_s`` against it. With a map and a reference (whose
    first paired pose is the initial pose), also the scan matcher's start score and its
    ``min_score``."""
    raw = log if isinstance(log, CarmenLog) else read_carmen(log)
    config = load_stack_config(params_file)
    neo, amcl = config.neo_localization2_node, config.amcl
    # every input is read (and checked) before the calibration runs
    grid = None
    if map_yaml is not None:
        grid = map_yaml if isinstance(map_yaml, OccupancyGrid) else load_map(map_yaml)
    ref = reference if isinstance(reference, CarmenLog) or reference is None else read_carmen(reference)
    cal = calibrate_log(raw, seed=seed)
    warnings = check_params(cal, neo=neo, amcl=amcl, odom_time_offset_s=odom_time_offset_s)
    score = math.nan
    if grid is not None:
        pairs = _pair_with_reference(raw, ref)
        start: SE2 | None = None
        first = 0
        if ref is not None and pairs:
            first = min(pairs)
            start = ref.lasers[pairs[first]].laser_pose * raw.lasers[first].laser_in_base.inverse()
        if start is not None:
            score = start_score(raw, grid, neo, start, first_index=first)
            w = check_min_score(neo.min_score, score)
            if w is not None:
                warnings.append(w)
    overrides = param_overrides(cal, neo=neo, amcl=amcl, start_score=None if math.isnan(score) else score)
    return RunCalibration(cal, score, tuple(warnings), overrides)


def write_params_file(
    overrides: Mapping[str, Mapping[str, float | bool]],
    out: str | Path,
    *,
    base: str | Path | None = None,
    header: str = "",
) -> Path:
    """Write a ROS 2 parameter file: ``base`` (a file or built-in id; ``None``: only the
    changes, the rest defaults) with ``overrides`` (node -> key -> value) on top, and
    ``header`` as leading comment lines. The result is loaded back (validated) before
    returning its path."""
    raw: dict[str, Any] = {}
    if base is not None:
        data, _ = read_builtin_or_file(base, "params", "parameter")
        raw = dict(data or {})
    for node, keys in overrides.items():
        section = raw.setdefault(node, {}).setdefault("ros__parameters", {})
        for k, v in keys.items():
            section[k] = v
    p = Path(out)
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    text = "\n".join(lines) + ("\n" if lines else "") + yaml.safe_dump(raw, sort_keys=False)
    p.write_text(text, encoding="utf-8")
    load_stack_config(p)
    return p


def _pose_list(p: SE2) -> list[float]:
    return [p.x, p.y, p.yaw]


def localize_carmen(
    log: str | Path | CarmenLog,
    map_yaml: str | Path | OccupancyGrid,
    *,
    reference: str | Path | CarmenLog | None = None,
    localizer: str = "amcl",
    params_file: str | Path | None = None,
    params: object = None,
    seed: int = 0,
    initial_pose: SE2 | None = None,
    initial_std: tuple[float, float] = (0.1, math.radians(3.0)),
    exclude_reference: Sequence[int] = (),
    measurements: str = "all",
    odom_time_offset_s: float = 0.0,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run ``localizer`` (``amcl`` or ``scan_matcher``) over the raw ``log`` on the map.

    Args:
        log: the raw CARMEN log (odometry + scans).
        map_yaml: a nav2 map (YAML) or a grid, in the reference frame.
        reference: a corrected log of the same run; its scans are paired with
            the raw ones by identical ranges (:func:`match_scans`).
        localizer: a name in :data:`~amrdock.localization.LOCALIZERS`.
        params_file: ROS 2 parameter file (defaults: the thesis's values);
            ``params`` overrides it with the node's dataclass.
        initial_pose: start pose in ``map``; default: the reference pose of the
            first paired scan (processing starts there) or ``initial_pose`` of
            the parameters.
        initial_std: ``(xy_m, yaw_rad)`` spread of the initial pose.
        exclude_reference: reference indices whose scans built the map; their raw
            scans are neither used as measurements nor evaluated.
        measurements: ``"all"`` raw scans (except excluded ones) or only the
            ``"held_out"`` reference-paired ones; the others still move the
            odometry.
        odom_time_offset_s: read each scan's odometry at ``stamp + offset``
            (:func:`estimate_odom_time_offset`); 0 uses the logged odometry.

    Returns:
        A JSON-ready document: counts, ``pos_err_m`` and ``yaw_err_deg``
        distributions (with a reference), ``update_ms``, and the estimated
        ``trajectory`` ``[stamp_s, x, y, yaw]`` of every processed scan.
    """
    if localizer not in LOCALIZERS:
        raise ConfigError(
            "<localize>", "localizer", f"unknown localizer {localizer!r} (known: {', '.join(LOCALIZERS)})"
        )
    if measurements not in ("all", "held_out"):
        raise ConfigError("<localize>", "measurements", "must be 'all' or 'held_out'")
    raw = log if isinstance(log, CarmenLog) else read_carmen(log)
    grid = map_yaml if isinstance(map_yaml, OccupancyGrid) else load_map(map_yaml)
    # the whole file is checked: a misspelled node is an error, not silently the defaults
    node_params = params if params is not None else getattr(load_stack_config(params_file), _NODE[localizer])
    loc: Localizer = LOCALIZERS[localizer](grid, node_params, np.random.default_rng(seed))
    ref = reference if isinstance(reference, CarmenLog) or reference is None else read_carmen(reference)
    pairs = _pair_with_reference(raw, ref)
    if ref is not None and not pairs:
        raise ConfigError(
            ref.source,
            "reference",
            f"none of its {len(ref.lasers)} scans has the ranges of a scan of {raw.source}:"
            " not a corrected log of the same run",
        )
    excluded = {k for k, ri in pairs.items() if ri in set(exclude_reference)}
    first = min(pairs) if pairs else 0
    odom = (
        odometry_at(raw.lasers, odom_time_offset_s)
        if odom_time_offset_s
        else [r.odom_pose for r in raw.lasers]
    )
    if initial_pose is None and ref is not None and pairs:
        initial_pose = ref.lasers[pairs[first]].laser_pose * raw.lasers[first].laser_in_base.inverse()
    if initial_pose is not None:
        cov = np.diag([initial_std[0] ** 2, initial_std[0] ** 2, initial_std[1] ** 2])
        loc.set_initial_pose(initial_pose, cov)
    run = _replay(
        loc,
        raw,
        odom,
        ref,
        pairs,
        first=first,
        skip=excluded,
        held_out_only=measurements == "held_out",
        progress=progress,
    )
    return _document(
        raw,
        ref,
        run,
        localizer=localizer,
        seed=seed,
        measurements=measurements,
        odom_time_offset_s=odom_time_offset_s,
        scans_excluded=len(excluded),
    )


def _pair_with_reference(raw: CarmenLog, ref: CarmenLog | None) -> dict[int, int]:
    """Raw laser index -> reference laser index of the scans with identical ranges
    (:func:`match_scans`); empty without a reference."""
    pairs: dict[int, int] = {}
    if ref is not None:
        for ri, k in enumerate(match_scans(raw.lasers, ref.lasers)):
            if k >= 0:
                pairs[k] = ri
    return pairs


@dataclass(slots=True)
class _Replay:
    """What :func:`_replay` measured, in processing order."""

    used: int = 0  # scans given to the localizer
    update_ms: list[float] = field(default_factory=list)  # wall time of updates that ran
    trajectory: list[list[float]] = field(default_factory=list)  # [stamp_s, x_m, y_m, yaw_rad] in map
    errs_xy: list[float] = field(default_factory=list)  # position error (m) at paired scans
    errs_yaw: list[float] = field(default_factory=list)  # yaw error (deg) at paired scans


def _replay(
    loc: Localizer,
    raw: CarmenLog,
    odom: Sequence[SE2],
    ref: CarmenLog | None,
    pairs: Mapping[int, int],
    *,
    first: int,
    skip: Set[int],
    held_out_only: bool,
    progress: Callable[[str], None] | None,
) -> _Replay:
    """Feed the raw scans from index ``first`` on to ``loc`` with their odometry.

    ``odom[k]`` is the base pose in ``odom`` for raw scan ``k``; scans in ``skip``
    and, with ``held_out_only``, scans without a reference pair (``pairs``: raw ->
    reference index) are left out. After every scan the base pose in ``map``
    (``map_to_odom * odom``) is recorded and, at paired scans, compared with the
    reference base pose (reference laser pose times the inverse laser mount).
    """
    run = _Replay()
    for k in range(first, len(raw.lasers)):
        rec = raw.lasers[k]
        if k in skip:
            continue
        if held_out_only and k not in pairs:
            continue
        obs = Observation(rec.stamp_s, (rec.beams(),))
        t0 = time.perf_counter()
        est = loc.update(obs, odom[k])
        if est is not None:
            run.update_ms.append((time.perf_counter() - t0) * 1e3)
        run.used += 1
        pose = loc.map_to_odom * odom[k]
        run.trajectory.append([rec.stamp_s, *_pose_list(pose)])
        if ref is not None and k in pairs:
            truth = ref.lasers[pairs[k]].laser_pose * rec.laser_in_base.inverse()
            run.errs_xy.append(math.hypot(pose.x - truth.x, pose.y - truth.y))
            run.errs_yaw.append(math.degrees(wrap_angle(pose.yaw - truth.yaw)))
        if progress is not None and run.used % 200 == 0:
            progress(f"{run.used} scans, {len(run.errs_xy)} evaluated")
    return run


def _document(
    raw: CarmenLog,
    ref: CarmenLog | None,
    run: _Replay,
    *,
    localizer: str,
    seed: int,
    measurements: str,
    odom_time_offset_s: float,
    scans_excluded: int,
) -> dict[str, Any]:
    """The JSON-ready result of :func:`localize_carmen` (error fields only with a reference)."""
    doc: dict[str, Any] = {
        "experiment": "localize_carmen",
        "log": raw.source,
        "localizer": localizer,
        "seed": seed,
        "measurements": measurements,
        "odom_time_offset_s": odom_time_offset_s,
        "scans_total": len(raw.lasers),
        "scans_used": run.used,
        "scans_excluded": scans_excluded,
        "update_ms": distribution(run.update_ms),
        "trajectory": run.trajectory,
    }
    if ref is not None:
        doc["reference"] = ref.source
        doc["evaluated"] = len(run.errs_xy)
        doc["pos_err_m"] = distribution(run.errs_xy)
        doc["yaw_err_deg"] = distribution(run.errs_yaw)
        doc["errors_m"] = run.errs_xy
        doc["errors_yaw_deg"] = run.errs_yaw
    doc["update_times_ms"] = run.update_ms
    return doc


def run_csail_experiment(
    data_dir: str | Path,
    *,
    out_dir: str | Path | None = None,
    localizer: str = "amcl",
    params: object = "csail",
    seed: int = 0,
    measurements: str = "all",
    resolution_m: float = 0.05,
    calibrate_time_offset: bool = True,
) -> dict[str, Any]:
    """The MIT CSAIL protocol: map from the even reference scans, localize with the raw
    odometry and every scan not used for the map, compare with the odd reference poses.

    With ``calibrate_time_offset`` the laser-odometry latency is estimated from the even
    (mapping) scans only (:func:`estimate_odom_time_offset`). ``params``: ``"csail"``
    (:func:`csail_params`), ``None`` (the defaults, i.e. the thesis's values) or the
    node's dataclass.

    ``data_dir`` holds ``mit-csail.clf`` and ``csail-corrected.log.gz``; the map is written
    to ``out_dir/csail_even_map.yaml`` when ``out_dir`` is given.
    """
    d = Path(data_dir)
    raw = read_carmen(d / "mit-csail.clf")
    ref = read_carmen(d / "csail-corrected.log.gz")
    even = list(range(0, len(ref.lasers), 2))
    grid = build_reference_map([ref.lasers[i] for i in even], resolution_m=resolution_m)
    offset = estimate_odom_time_offset(raw, ref, even) if calibrate_time_offset else 0.0
    map_src: str | OccupancyGrid = grid
    if out_dir is not None:
        map_src = str(save_map(grid, Path(out_dir) / "csail_even_map.yaml"))
    node_params = csail_params(localizer) if params == "csail" else params
    doc = localize_carmen(
        raw,
        grid if isinstance(map_src, OccupancyGrid) else map_src,
        reference=ref,
        localizer=localizer,
        params=node_params,
        seed=seed,
        exclude_reference=even,
        measurements=measurements,
        odom_time_offset_s=offset,
    )
    doc["map"] = map_src if isinstance(map_src, str) else "<even reference scans, in memory>"
    doc["map_scans"] = len(even)
    doc["params"] = "csail" if params == "csail" else ("defaults" if params is None else "custom")
    return doc


def run_csail_trial(data_dir: str | Path, localizer: str, *, seed: int) -> dict[str, Any]:
    """One :func:`run_csail_experiment` as a benchmark trial: ``{"errors_m",
    "errors_yaw_deg", "update_times_ms", "map_scans", "odom_time_offset_s"}`` (JSON-ready)."""
    doc = run_csail_experiment(data_dir, localizer=localizer, seed=seed)
    return {
        "errors_m": [float(e) for e in doc["errors_m"]],
        "errors_yaw_deg": [float(e) for e in doc["errors_yaw_deg"]],
        "update_times_ms": [float(t) for t in doc["update_times_ms"]],
        "map_scans": doc.get("map_scans"),
        "odom_time_offset_s": doc.get("odom_time_offset_s"),
    }


def csail_rows(
    units: Sequence[tuple[str, int]], results: Sequence[Mapping[str, Any]], *, trials: int, seed: int
) -> list[dict[str, Any]]:
    """One row per ``method`` from the :func:`run_csail_trial` results of ``units``
    (``(localizer, k)``, seed ``seed + k``)."""
    rows: list[dict[str, Any]] = []
    for name in dict.fromkeys(u[0] for u in units):
        mine = [(k, r) for (n, k), r in zip(units, results, strict=True) if n == name]
        pos: list[float] = []
        yaw: list[float] = []
        upd: list[float] = []
        per_seed: list[dict[str, float]] = []
        for k, res in mine:
            errs = np.asarray(res["errors_m"], dtype=np.float64)
            pos.extend(100.0 * errs)
            yaw.extend(np.asarray(res["errors_yaw_deg"], dtype=np.float64))
            upd.extend(res["update_times_ms"])
            per_seed.append(
                {
                    "seed": seed + k,
                    "pos_p50_cm": float(100 * np.median(errs)),
                    "pos_p95_cm": float(100 * np.percentile(errs, 95)),
                }
            )
        last = mine[-1][1] if mine else {}
        rows.append(
            {
                "method": name,
                "condition": "csail_half_map",
                "trials": trials,
                "evaluated_poses": len(pos) // max(trials, 1),
                "map_scans": last.get("map_scans"),
                "odom_time_offset_s": last.get("odom_time_offset_s"),
                "pos_err_cm": distribution(pos),
                "yaw_err_deg": distribution(yaw),
                "update_ms": distribution(upd),
                "per_seed": per_seed,
            }
        )
    return rows


def run_csail_bench(
    data_dir: str | Path,
    *,
    trials: int = 3,
    seed: int = 0,
    localizers: Sequence[str] = ("amcl", "scan_matcher"),
    progress: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """:func:`run_csail_experiment` for each localizer and ``trials`` seeds: one row per
    ``method`` with ``pos_err_cm`` and ``yaw_err_deg`` over every evaluated pose of all
    seeds, the per-seed medians and p95s, and ``update_ms``. Trial ``(localizer, k)`` is
    :func:`run_csail_trial` with seed ``seed + k``."""
    units = [(name, k) for name in localizers for k in range(trials)]
    results: list[dict[str, Any]] = []
    for name, k in units:
        results.append(run_csail_trial(data_dir, name, seed=seed + k))
        if progress is not None:
            med = 100 * float(np.median(results[-1]["errors_m"]))
            progress(f"{name} seed {seed + k}: median {med:.1f} cm")
    return csail_rows(units, results, trials=trials, seed=seed)
