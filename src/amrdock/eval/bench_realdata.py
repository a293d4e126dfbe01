"""Real-data localization protocols (``amrdock bench realdata``) on ../shared/testdata.

Two protocols, each run with the stack's default localizer (the scan matcher)
and the parameters that :mod:`amrdock.localization.calibrate` fits to the log
itself (``fitted``: the thesis's values, raised where the calibration says they
are too small), next to the thesis's values unchanged (``thesis``):

* ``csail_raw_thinned`` (mit_csail_2d): the raw MIT CSAIL log with its own
  drifting odometry, thinned to one scan per metre or 30 deg of odometry
  motion. The map is built from the even scans of the corrected log; the
  localizer sees only raw scans that are not those (the odd, held-out
  reference scans plus thinned raw scans in between) and is scored at the odd
  reference poses. The calibration (latency, scale, noise) uses the whole raw
  log's scans and odometry only (no map, no reference); its latency is
  compensated (``odom_time_offset_s``).
* ``corrected_degraded`` (radish_corrected_logs, 13 buildings): the corrected
  log's poses are the reference. The map is built from its even scans; the
  odd scans are held out, thinned to one per metre or 30 deg of reference
  motion, and their odometry is derived from the reference increments and
  degraded with seeded noise (:class:`OdomDegradation`: 3 % long, a yaw drift
  of 1.5 deg per metre of random sign per seed, plus white noise). The
  calibration sees these scans and that odometry only. Scored at every
  held-out scan.

Frames: the log's world frame is ``map``; the derived odometry starts at the
first held-out reference pose, so ``map -> odom`` is initially the identity.
Errors are against the reference (a SLAM solution: agreement, not truth).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from amrdock.errors import ConfigError
from amrdock.eval.localize_carmen import build_reference_map, localize_carmen, odometry_at, start_score
from amrdock.eval.stats import distribution
from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.localization.calibrate import (
    Calibration,
    calibrate_log,
    check_min_score,
    check_params,
    param_overrides,
    required_params,
)
from amrdock.localization.carmen import CarmenLog, LaserRecord, match_scans, read_carmen
from amrdock.localization.params import NeoLocalizationParams
from amrdock.maps.grid import OccupancyGrid

__all__ = [
    "CORRECTED_LOGS",
    "REALDATA_LOGS",
    "OdomDegradation",
    "degrade_odometry",
    "fitted_neo_params",
    "realdata_rows",
    "run_realdata_trial",
    "thin_by_motion",
]

F64 = NDArray[np.float64]
CORRECTED_LOGS = (
    "acapulco", "aces", "belgioioso", "csail", "edmonton", "fhw", "freiburg-079", "freiburg-101",
    "freiburg-campus", "infinite-corridor", "intel", "orebro", "seattle",
)  # fmt: skip
REALDATA_LOGS = ("csail_raw", *CORRECTED_LOGS)
MAX_MAP_CELLS = 12_000_000  # above this the map is built at 10 cm (the scan matcher's field is 16 B/cell)


@dataclass(frozen=True, slots=True)
class OdomDegradation:
    """How derived odometry is degraded, per increment of ``d`` metres and ``a`` radians.

    The odometry translation is ``(1 + scale_error)`` times the true one plus white
    noise of ``trans_std_per_sqrt_m * sqrt(d)`` per axis; its yaw increment is the true
    one plus ``sign * yaw_drift_rad_per_m * d`` (the sign drawn once per seed) plus white
    noise of ``yaw_std_per_sqrt_m * sqrt(d)`` and ``rot_std * |a|``.
    """

    scale_error: float = 0.03
    yaw_drift_rad_per_m: float = math.radians(1.5)
    trans_std_per_sqrt_m: float = 0.01
    yaw_std_per_sqrt_m: float = math.radians(0.3)
    rot_std: float = 0.01


def thin_by_motion(poses: F64, *, min_d_m: float = 1.0, min_a_rad: float = math.radians(30.0)) -> list[int]:
    """Indices into ``poses`` ``(K, 3)`` keeping the first and then every pose that moved at
    least ``min_d_m`` or turned at least ``min_a_rad`` from the last kept one."""
    if poses.shape[0] == 0:
        return []
    keep = [0]
    for i in range(1, poses.shape[0]):
        last = poses[keep[-1]]
        if (
            math.hypot(*(poses[i, :2] - last[:2])) >= min_d_m
            or abs(wrap_angle(poses[i, 2] - last[2])) >= min_a_rad
        ):
            keep.append(i)
    return keep


def degrade_odometry(truth: F64, noise: OdomDegradation, seed: int) -> F64:
    """Odometry poses ``(K, 3)`` in ``odom`` (starting at ``truth[0]``) from the true poses
    ``(K, 3)`` (``x_m, y_m, yaw_rad``), degraded per increment as :class:`OdomDegradation`
    says; the same ``seed`` gives the same odometry."""
    rng = np.random.default_rng(seed)
    sign = 1.0 if rng.random() < 0.5 else -1.0
    out = np.empty_like(truth)
    out[0] = truth[0]
    for i in range(1, truth.shape[0]):
        inc = SE2(*truth[i - 1]).inverse() * SE2(*truth[i])
        d = math.hypot(inc.x, inc.y)
        e = rng.standard_normal(3)
        dx = (1.0 + noise.scale_error) * inc.x + noise.trans_std_per_sqrt_m * math.sqrt(d) * e[0]
        dy = (1.0 + noise.scale_error) * inc.y + noise.trans_std_per_sqrt_m * math.sqrt(d) * e[1]
        dyaw = (
            inc.yaw
            + sign * noise.yaw_drift_rad_per_m * d
            + (noise.yaw_std_per_sqrt_m * math.sqrt(d) + noise.rot_std * abs(inc.yaw)) * e[2]
        )
        p = SE2(*out[i - 1]) * SE2(dx, dy, dyaw)
        out[i] = (p.x, p.y, p.yaw)
    return out


def fitted_neo_params(
    cal: Calibration, base: NeoLocalizationParams | None = None, *, start_score: float | None = None
) -> NeoLocalizationParams:
    """``base`` (default: the thesis's values) with the changes
    :func:`~amrdock.localization.calibrate.param_overrides` finds for ``cal`` (and the
    scan matcher's ``start_score`` on the map)."""
    base = base or NeoLocalizationParams()
    over = param_overrides(cal, neo=base, start_score=start_score).get("neo_localization2_node", {})
    return replace(base, **over)  # type: ignore[arg-type]


def _poses(recs: Sequence[LaserRecord]) -> F64:
    return np.array([r.laser_pose.as_array() for r in recs], dtype=np.float64).reshape(-1, 3)


def _resolution(scans: Sequence[LaserRecord]) -> float:
    p = _poses(scans)
    ext = p[:, :2].max(axis=0) - p[:, :2].min(axis=0) + 2.0 * 30.0  # scans reach out ~30 m
    return 0.05 if float(ext[0] * ext[1]) / 0.05**2 <= MAX_MAP_CELLS else 0.1


def _degraded_log(ref: CarmenLog, held: Sequence[int], noise: OdomDegradation, seed: int) -> CarmenLog:
    """The held-out reference scans ``held`` as a raw log: odometry from
    :func:`degrade_odometry`, the laser at the robot's origin (as in these logs), stamps
    kept when increasing, else one second per scan."""
    recs = [ref.lasers[i] for i in held]
    odo = degrade_odometry(_poses(recs), noise, seed)
    stamps = np.array([r.stamp_s for r in recs])
    if not np.all(np.diff(stamps) > 0):
        stamps = stamps[0] + np.arange(len(recs), dtype=np.float64)
    out = []
    for r, o, t in zip(recs, odo, stamps, strict=True):
        pose = SE2(float(o[0]), float(o[1]), float(o[2]))
        out.append(replace(r, stamp_s=float(t), laser_pose=pose * r.laser_in_base, odom_pose=pose))
    return CarmenLog(f"{ref.source} (held-out, degraded odometry seed {seed})", {}, (), tuple(out))


def _thinned_raw(raw: CarmenLog, ref: CarmenLog, even: set[int], offset_s: float) -> CarmenLog:
    """The raw CSAIL log without the scans that built the map: the odd-reference-paired
    scans plus, between them, raw scans thinned to 1 m / 30 deg of odometry motion; the
    odometry re-sampled at ``stamp + offset_s`` over the whole log first."""
    if offset_s:
        odom = odometry_at(raw.lasers, offset_s)
        raw = replace(
            raw,
            lasers=tuple(
                replace(r, odom_pose=o, laser_pose=o * r.laser_in_base)
                for r, o in zip(raw.lasers, odom, strict=True)
            ),
        )
    pairs = match_scans(raw.lasers, ref.lasers)
    mapped = {pairs[i] for i in even if pairs[i] >= 0}
    held = {pairs[i] for i in range(len(pairs)) if i not in even and pairs[i] >= 0}
    first = min(held)
    cand = [k for k in range(first, len(raw.lasers)) if k not in mapped]
    odo = np.array([raw.lasers[k].odom_pose.as_array() for k in cand])
    keep: list[int] = []
    last: F64 | None = None
    for k, p in zip(cand, odo, strict=True):
        moved = last is None or (
            math.hypot(*(p[:2] - last[:2])) >= 1.0 or abs(wrap_angle(p[2] - last[2])) >= math.radians(30.0)
        )
        if k in held or moved:
            keep.append(k)
            last = p
    return CarmenLog(raw.source + " (thinned)", raw.params, raw.odometry, tuple(raw.lasers[k] for k in keep))


def _run(
    log: CarmenLog,
    grid: OccupancyGrid,
    ref: CarmenLog,
    params: NeoLocalizationParams,
    *,
    seed: int,
) -> dict[str, Any]:
    """The scan matcher over ``log`` on ``grid``, scored at the scans paired with ``ref``."""
    doc = localize_carmen(log, grid, reference=ref, localizer="scan_matcher", params=params, seed=seed)
    return {
        "errors_m": [float(e) for e in doc["errors_m"]],
        "errors_yaw_deg": [float(e) for e in doc["errors_yaw_deg"]],
        "update_times_ms": [float(t) for t in doc["update_times_ms"]],
        "scans_used": int(doc["scans_used"]),
    }


def _start_pose(log: CarmenLog, ref: CarmenLog) -> tuple[SE2, int]:
    """The first scan of ``log`` that ``ref`` has and the base pose in ``map`` there (its
    reference pose times the inverse laser mount): ``(pose, index into log.lasers)``."""
    pairs = match_scans(log.lasers, ref.lasers)
    ri = next(i for i, k in enumerate(pairs) if k >= 0)
    return ref.lasers[ri].laser_pose * log.lasers[pairs[ri]].laser_in_base.inverse(), pairs[ri]


def run_realdata_trial(
    data_dir: str | Path, log_name: str, *, seed: int, max_scans: int | None = None
) -> dict[str, Any]:
    """One protocol run on ``log_name`` (a name in :data:`REALDATA_LOGS`) with ``seed``:
    ``{"protocol", "log", "map_scans", "map_resolution_m", "step_m", "calibration",
    "fitted", "warnings", "variants": {"fitted": run, "thesis": run}}``, each run with
    ``errors_m``, ``errors_yaw_deg``, ``update_times_ms``, ``scans_used`` (JSON-ready).

    ``data_dir`` is the testdata folder (holding ``mit_csail_2d`` and
    ``radish_corrected_logs``); ``max_scans`` keeps only the first scans of a corrected
    log (a short run for tests; not for ``csail_raw``).
    """
    d = Path(data_dir)
    thesis = NeoLocalizationParams()
    if log_name == "csail_raw":
        raw = read_carmen(d / "mit_csail_2d" / "mit-csail.clf")
        ref = read_carmen(d / "mit_csail_2d" / "csail-corrected.log.gz")
        even = list(range(0, len(ref.lasers), 2))
        map_scans = [ref.lasers[i] for i in even]
        cal = calibrate_log(raw, seed=seed)
        logs = {
            "fitted": _thinned_raw(raw, ref, set(even), cal.latency_applied_s),
            "thesis": _thinned_raw(raw, ref, set(even), 0.0),
        }
        protocol = "csail_raw_thinned"
    elif log_name in CORRECTED_LOGS:
        ref = read_carmen(d / "radish_corrected_logs" / f"{log_name}-corrected.log.gz")
        if max_scans is not None:
            ref = replace(ref, lasers=ref.lasers[:max_scans])
        even = list(range(0, len(ref.lasers), 2))
        odd = list(range(1, len(ref.lasers), 2))
        map_scans = [ref.lasers[i] for i in even]
        held = [odd[i] for i in thin_by_motion(_poses([ref.lasers[i] for i in odd]))]
        log = _degraded_log(ref, held, OdomDegradation(), seed)
        cal = calibrate_log(log, seed=seed)
        logs = {"fitted": log, "thesis": log}
        protocol = "corrected_degraded"
    else:
        raise ConfigError(
            "<realdata>", "log", f"unknown log {log_name!r} (known: {', '.join(REALDATA_LOGS)})"
        )
    res = _resolution(map_scans)
    grid = build_reference_map(map_scans, resolution_m=res)
    start, first = _start_pose(logs["fitted"], ref)
    score = start_score(logs["fitted"], grid, thesis, start, first_index=first)
    fitted = fitted_neo_params(cal, thesis, start_score=score)
    warnings = [w.message for w in check_params(cal, neo=thesis, odom_time_offset_s=0.0)]
    w_score = check_min_score(thesis.min_score, score)
    if w_score is not None:
        warnings.append(w_score.message)
    steps = np.diff(np.array([r.odom_pose.as_array() for r in logs["fitted"].lasers])[:, :2], axis=0)
    variants = {
        name: _run(logs[name], grid, ref, p, seed=seed)
        for name, p in (("fitted", fitted), ("thesis", thesis))
    }
    return {
        "protocol": protocol,
        "log": log_name,
        "map_scans": len(map_scans),
        "map_resolution_m": res,
        "step_m": float(np.median(np.hypot(steps[:, 0], steps[:, 1]))) if len(steps) else 0.0,
        "calibration": cal.as_dict(),
        "start_score": score,
        "fitted": {
            k: float(getattr(fitted, k))
            for k in (*required_params(cal)["neo_localization2_node"], "min_score")
        },
        "warnings": warnings,
        "variants": variants,
    }


def realdata_rows(
    units: Sequence[tuple[str, int]], results: Sequence[Mapping[str, Any]], *, seed: int
) -> list[dict[str, Any]]:
    """One row per ``(log, variant)``: keyed by ``condition`` (the protocol), ``route`` (the
    log) and ``variant`` (``fitted``, ``thesis``), ``method`` ``scan_matcher``; ``pos_err_cm``
    and ``yaw_err_deg`` over every scored pose of all seeds, the per-seed p95, whether
    every seed met the 0.3 m p95 target, and the calibration of the first seed."""
    rows: list[dict[str, Any]] = []
    for name in dict.fromkeys(u[0] for u in units):
        mine = [(k, r) for (n, k), r in zip(units, results, strict=True) if n == name]
        if not mine:
            continue
        first = mine[0][1]
        for variant in ("fitted", "thesis"):
            pos: list[float] = []
            yaw: list[float] = []
            upd: list[float] = []
            per_seed = []
            for k, r in mine:
                v = r["variants"][variant]
                e = 100.0 * np.asarray(v["errors_m"], dtype=np.float64)
                pos.extend(e.tolist())
                yaw.extend(v["errors_yaw_deg"])
                upd.extend(v["update_times_ms"])
                per_seed.append(
                    {"seed": seed + k, "pos_p95_cm": float(np.percentile(e, 95)) if e.size else None}
                )
            rows.append(
                {
                    "condition": first["protocol"],
                    "route": name,
                    "variant": variant,
                    "method": "scan_matcher",
                    "trials": len(mine),
                    "evaluated_poses": len(pos) // len(mine),
                    "map_scans": first["map_scans"],
                    "map_resolution_m": first["map_resolution_m"],
                    "step_m": first["step_m"],
                    "pos_err_cm": distribution(pos),
                    "yaw_err_deg": distribution([abs(y) for y in yaw]),
                    "update_ms": distribution(upd),
                    "per_seed": per_seed,
                    "target_met": all(
                        s["pos_p95_cm"] is not None and s["pos_p95_cm"] <= 30.0 for s in per_seed
                    ),
                    "calibration": first["calibration"] if variant == "fitted" else None,
                    "params": first["fitted"] if variant == "fitted" else None,
                }
            )
    return rows
