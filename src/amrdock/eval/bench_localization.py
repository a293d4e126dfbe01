"""``amrdock bench localization``: the thesis's localization experiments (5.1) against ground truth.

For every route (``static``, ``aisle``, ``wall``, ``building`` of the
scenario) and trial, one simulation runs the real sensors: three lidars, the
wheel odometry and the IMU. A scripted follower on ground truth drives the
route at ``speed_mps`` (so that localization is measured apart from
navigation); for ``static`` the robot stands still at one of the
scenario's start poses. The stack under test, in sim time:

* the EKF (``ekf_filter_node``) fuses ``/wheel/odom`` and ``/imu/data``;
* every 40 ms the scan merger merges the latest three scans into the cloud
  and the virtual scan, deskewed to that instant with the EKF's twist;
* the four variants run side by side on the *same* data, each with its own
  seeded generator:

  - ``A_amcl_scan``: AMCL on the merged virtual scan;
  - ``B_amcl_cloud``: AMCL on the merged cloud (points in the base frame);
  - ``C_amcl_both``: AMCL on both, one sensor update per source in the same
    filter update (the thesis's "both /scan and /cloud");
  - ``D_scan_matcher``: the neo_localization2-style scan matcher on the cloud;

  and, beside them, ``*_tuned`` (AMCL with the ``amr-v1`` parameters,
  :data:`~amrdock.localization.params.TUNED_AMCL_OVERRIDES`),
  ``A_amcl_scan_alphas`` / ``A_amcl_scan_model`` (only one half of that set:
  the ablation) and ``D_scan_matcher_weak`` (D with ``weak_constraints``).

All localizers start at the true start pose with a covariance of
``init_std_m`` / ``init_std_deg`` and use the default parameters (the
thesis's values) unless ``params`` names a ROS 2 parameter file. The map is
the ground-truth occupancy grid at 0.05 m (walking people are not in it).

Measured per row (``route`` x ``variant``):

* ``pos_err_cm``, ``yaw_err_deg``: the pose the stack would use,
  ``map_to_odom * odom``, against ground truth, at every merge (25 Hz) from
  the start (the robot first stands still for ``warmup_s`` = 2 s, which lets
  the EKF learn the gyro bias);
* ``cov_xx``, ``cov_yy`` (m^2), ``cov_yawyaw`` (rad^2): the published
  covariance (what the thesis plotted), at every localizer update;
* ``nees``: normalized estimation error squared of each published pose
  against ground truth at its stamp, **divided by its 3 degrees of freedom**
  (1 = honest covariance);
* ``update_ms``: wall time of each localizer update (the merge excluded).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray

from amrdock.config.scenario import Scenario
from amrdock.errors import ConfigError
from amrdock.eval.localization_run import run_localization, variant_config
from amrdock.eval.stats import distribution
from amrdock.geometry.se2 import SE2
from amrdock.localization import (
    AmclParams,
    load_localization_params,
)
from amrdock.localization.params import tuned_amcl_params
from amrdock.maps.grid import OccupancyGrid
from amrdock.sim.mapping import world_map
from amrdock.sim.session import make_session
from amrdock.sim.simulator import SimOptions, Simulator
from amrdock.stack.config import StackConfig

__all__ = [
    "ABLATION_VARIANTS",
    "ALL_VARIANTS",
    "ROUTES",
    "TIMING_UNITS",
    "TUNED_VARIANTS",
    "VARIANTS",
    "WEAK_VARIANTS",
    "check_localization_rows",
    "describe_localization_unit",
    "lidar_plane_map",
    "load_localization_grid",
    "localization_rows",
    "localization_units",
    "plot_localization_boxes",
    "run_localization_bench",
    "run_localization_trial",
    "run_localization_unit",
    "write_localization_report",
]

ROUTES = ("static", "aisle", "wall", "building")
VARIANTS = ("A_amcl_scan", "B_amcl_cloud", "C_amcl_both", "D_scan_matcher")
# extra rows: AMCL with amrdock's matched parameters (localization.params.tuned_amcl_params)
TUNED_VARIANTS = ("A_amcl_scan_tuned", "B_amcl_cloud_tuned", "C_amcl_both_tuned")
# ablation of the tuned set on variant A: only its alphas, only its sensor model
ABLATION_VARIANTS = ("A_amcl_scan_alphas", "A_amcl_scan_model")
# the scan matcher with its opt-in weak-direction update (NeoLocalizationParams.weak_constraints)
WEAK_VARIANTS = ("D_scan_matcher_weak",)
ALL_VARIANTS = VARIANTS + TUNED_VARIANTS + ABLATION_VARIANTS + WEAK_VARIANTS
METRICS = ("pos_err_cm", "yaw_err_deg", "cov_xx", "cov_yy", "cov_yawyaw", "nees", "update_ms")
F64 = NDArray[np.float64]


@dataclass
class _Samples:
    pos_err_cm: list[float] = field(default_factory=list)
    yaw_err_deg: list[float] = field(default_factory=list)
    cov_xx: list[float] = field(default_factory=list)
    cov_yy: list[float] = field(default_factory=list)
    cov_yawyaw: list[float] = field(default_factory=list)
    nees: list[float] = field(default_factory=list)
    update_ms: list[float] = field(default_factory=list)
    modes: dict[str, int] = field(default_factory=dict)
    particles: list[float] = field(default_factory=list)

    def extend(self, other: _Samples) -> None:
        for m in METRICS:
            getattr(self, m).extend(getattr(other, m))
        self.particles.extend(other.particles)
        for k, v in other.modes.items():
            self.modes[k] = self.modes.get(k, 0) + v


def _short(variant: str) -> str:
    """Progress label: ``A``, ``At`` (tuned), ``Aa`` (alphas), ``Am`` (sensor model), ``D``, ``Dw``."""
    head, _, rest = variant.partition("_")
    tail = rest.rsplit("_", 1)[1] if rest.count("_") >= 2 else ""
    return head + tail[:1]


def _nees(err: F64, cov: F64) -> float:
    try:
        return float(err @ np.linalg.solve(cov, err)) / 3.0
    except np.linalg.LinAlgError:
        return math.inf


def lidar_plane_map(sim: Simulator, *, resolution_m: float = 0.05) -> OccupancyGrid:
    """Ground-truth map of what the lidars see: static geometry crossing the lidars' plane
    (+-1 cm), at ``resolution_m`` (the default band of ``world_map`` would also include
    pallet bases below the lidar plane)."""
    zs = [lidar.xyz[2] for lidar in sim.robot.lidars]
    return world_map(
        sim.world,
        sim.scenario.world.size,
        resolution_m=resolution_m,
        z_min_m=min(zs) - 0.01,
        z_max_m=max(zs) + 0.01,
    )


def _route_start(sc: Scenario, route: str, static_start: str | None) -> tuple[SE2, list[tuple[float, float]]]:
    if route == "static":
        return sc.start_pose(static_start or next(iter(sc.starts))), []
    if route not in sc.routes:
        raise ConfigError(sc.id, f"routes.{route}", f"no such route (known: {', '.join(sc.routes)})")
    pts = [tuple(p) for p in sc.routes[route]]
    heading = math.atan2(pts[1][1] - pts[0][1], pts[1][0] - pts[0][0])
    return SE2(pts[0][0], pts[0][1], heading), [(float(x), float(y)) for x, y in pts[1:]]


def run_localization_trial(
    scenario: Scenario,
    route: str,
    *,
    seed: int,
    variants: Sequence[str] = VARIANTS,
    params: Mapping[str, Any] | None = None,
    speed_mps: float = 1.0,
    static_s: float = 20.0,
    warmup_s: float = 2.0,
    score_from_s: float = 0.0,
    max_time_s: float = 120.0,
    static_start: str | None = None,
    init_std_m: float = 0.1,
    init_std_deg: float = 3.0,
    grid: OccupancyGrid | None = None,
) -> tuple[dict[str, _Samples], float]:
    """One simulated run of ``route`` with all ``variants``; returns their samples and the path (m).

    Each variant is a whole stack (:func:`~amrdock.eval.localization_run.variant_config`
    of the base configuration made of ``params``), hosted beside the others on the
    same sensors; its localizer's randomness is the variant's own child of ``seed``.
    """
    params = dict(params) if params is not None else load_localization_params(None)
    start, waypoints = _route_start(scenario, route, static_start)
    base = StackConfig(
        amcl=params["amcl"],
        neo_localization2_node=params["neo_localization2_node"],
        ekf_filter_node=params["ekf_filter_node"],
    )
    streams = np.random.SeedSequence(seed).spawn(len(ALL_VARIANTS))
    res = run_localization(
        scenario,
        {v: variant_config(v, base) for v in variants},
        start=start,
        waypoints=waypoints,
        seed=seed,
        grid=grid,
        rngs={v: np.random.default_rng(streams[ALL_VARIANTS.index(v)]) for v in variants},
        init_std_m=init_std_m,
        init_std_deg=init_std_deg,
        speed_mps=speed_mps,
        warmup_s=warmup_s,
        static_s=static_s,
        score_from_s=score_from_s,
        max_time_s=max_time_s,
    )
    out: dict[str, _Samples] = {}
    for v, vs in res.samples.items():
        p = vs.pose
        out[v] = _Samples(
            pos_err_cm=p.pos_err_cm,
            yaw_err_deg=p.yaw_err_deg,
            cov_xx=p.cov_xx,
            cov_yy=p.cov_yy,
            cov_yawyaw=p.cov_yawyaw,
            nees=p.nees,
            update_ms=vs.update_ms,
            modes=vs.modes,
            particles=vs.particles,
        )
    return out, res.path_m


def _row(route: str, variant: str, smp: _Samples, trials: int, path_m: float) -> dict[str, Any]:
    row: dict[str, Any] = {"route": route, "variant": variant, "trials": trials, "path_m": path_m}
    for m in METRICS:
        row[m] = distribution(getattr(smp, m))
    row["nees_dof"] = 3
    total = sum(smp.modes.values())
    row["modes"] = {k: v / total for k, v in sorted(smp.modes.items())} if total else {}
    if smp.particles:
        row["particles"] = distribution(smp.particles)
    return row


TIMING_UNITS = ("D_scan_matcher_solo", "amcl_2000p", "amcl_2000p_tuned")
_AMCL_2000P = ("A_amcl_scan", "B_amcl_cloud", "C_amcl_both")


def localization_units(
    trials: int,
    *,
    routes: Sequence[str] = ROUTES,
    variants: Sequence[str] = ALL_VARIANTS,
    timing_runs: bool = True,
) -> list[tuple[str, int]]:
    """The trials of a run, in order: ``(route, k)`` for every route and ``k < trials``, then
    the timing runs ``(name, 0)`` of :data:`TIMING_UNITS` that ``variants`` call for."""
    units = [(route, k) for route in routes for k in range(trials)]
    if timing_runs:
        if "D_scan_matcher" in variants:
            units.append(("D_scan_matcher_solo", 0))
        if any(v.startswith(("A_", "B_", "C_")) for v in variants):
            units += [("amcl_2000p", 0), ("amcl_2000p_tuned", 0)]
    return units


def run_localization_unit(
    scenario: Scenario,
    unit: tuple[str, int],
    *,
    grid: OccupancyGrid,
    params: Mapping[str, Any],
    seed: int,
    variants: Sequence[str] = ALL_VARIANTS,
    speed_mps: float = 1.0,
) -> dict[str, Any]:
    """One trial of :func:`localization_units` through :func:`run_localization_trial`;
    returns ``{"samples": {variant: samples}, "path_m": m, "wall_s": s}`` (JSON-ready).

    Route trial ``k`` uses seed ``seed + k`` (the static route stands at the
    scenario's ``k``-th start, cyclically); the timing runs use ``seed`` on the
    building route: the scan matcher alone (``D_scan_matcher_solo``) and AMCL held
    at exactly 2000 particles (``min = max = 2000``) with the thesis's and the tuned
    parameters, every source (``amcl_2000p``, ``amcl_2000p_tuned``).
    """
    name, k = unit
    t0 = time.perf_counter()
    if name in ROUTES:
        starts = list(scenario.starts)
        smp, path = run_localization_trial(
            scenario,
            name,
            seed=seed + k,
            variants=variants,
            params=params,
            speed_mps=speed_mps,
            grid=grid,
            static_start=starts[k % len(starts)],
        )
    elif name == "D_scan_matcher_solo":
        smp, path = run_localization_trial(
            scenario,
            "building",
            seed=seed,
            variants=["D_scan_matcher"],
            params=params,
            speed_mps=speed_mps,
            grid=grid,
        )
    elif name in ("amcl_2000p", "amcl_2000p_tuned"):
        base: AmclParams = params["amcl"]
        amcl = tuned_amcl_params(base) if name.endswith("_tuned") else base
        fixed = dict(params)
        fixed["amcl"] = replace(amcl, min_particles=2000, max_particles=2000)
        smp, path = run_localization_trial(
            scenario,
            "building",
            seed=seed,
            variants=_AMCL_2000P,
            params=fixed,
            speed_mps=speed_mps,
            grid=grid,
        )
    else:
        raise ConfigError("<bench localization>", "unit", f"unknown trial {name!r}")
    return {
        "samples": {v: asdict(s) for v, s in smp.items()},
        "path_m": path,
        "wall_s": time.perf_counter() - t0,
    }


def describe_localization_unit(unit: tuple[str, int], trials: int, result: Mapping[str, Any]) -> str:
    """The progress line of one finished trial (position error p95 per variant)."""
    name, k = unit
    parts = ", ".join(
        f"{_short(v)} {np.percentile(s['pos_err_cm'], 95):.1f}"
        for v, s in result["samples"].items()
        if s["pos_err_cm"]
    )
    which = f"{name} trial {k + 1}/{trials}" if name in ROUTES else f"timing run {name}"
    return f"{which} ({result['path_m']:.0f} m, {result['wall_s']:.0f} s wall): pos p95 cm {parts}"


def _samples(data: Mapping[str, Any]) -> _Samples:
    return _Samples(**{k: data[k] for k in (*METRICS, "modes", "particles")})


def localization_rows(
    units: Sequence[tuple[str, int]],
    results: Sequence[Mapping[str, Any]],
    *,
    trials: int,
    variants: Sequence[str] = ALL_VARIANTS,
) -> tuple[list[dict[str, Any]], dict[tuple[str, str], _Samples]]:
    """Rows ``route`` x ``variant`` (then the timing rows) from :func:`run_localization_unit`
    results, and every route's samples by ``(route, variant)`` (for the report)."""
    acc: dict[tuple[str, str], _Samples] = {}
    paths: dict[str, list[float]] = {}
    timing: list[dict[str, Any]] = []
    for (name, _), res in zip(units, results, strict=True):
        smp = {v: _samples(d) for v, d in res["samples"].items()}
        path = float(res["path_m"])
        if name in ROUTES:
            paths.setdefault(name, []).append(path)
            for v in variants:
                acc.setdefault((name, v), _Samples()).extend(smp[v])
        elif name == "D_scan_matcher_solo":
            timing.append(_row("building", name, smp["D_scan_matcher"], 1, path))
        else:
            label = "_tuned" if name.endswith("_tuned") else ""
            timing += [_row("building", f"{v}{label}_2000p", smp[v], 1, path) for v in _AMCL_2000P]
    rows = [
        _row(route, v, acc[(route, v)], trials, float(np.mean(route_paths)))
        for route, route_paths in paths.items()
        for v in variants
    ]
    return rows + timing, acc


def load_localization_grid(scenario: Scenario, *, seed: int) -> OccupancyGrid:
    """The localizers' map of ``scenario``: :func:`lidar_plane_map` of a fresh session."""
    session = make_session(scenario, seed=seed, options=SimOptions(camera=False))
    try:
        return lidar_plane_map(session.sim)
    finally:
        session.close()


def check_localization_rows(routes: Sequence[str], variants: Sequence[str]) -> None:
    """Raise :class:`ConfigError` for an unknown route or variant."""
    for v in variants:
        if v not in ALL_VARIANTS:
            raise ConfigError(
                "<bench localization>",
                "variants",
                f"unknown variant {v!r} (known: {', '.join(ALL_VARIANTS)})",
            )
    for r in routes:
        if r not in ROUTES:
            raise ConfigError(
                "<bench localization>", "routes", f"unknown route {r!r} (known: {', '.join(ROUTES)})"
            )


def run_localization_bench(
    scenario: Scenario,
    *,
    trials: int = 3,
    seed: int = 0,
    routes: Sequence[str] = ROUTES,
    variants: Sequence[str] = ALL_VARIANTS,
    report_dir: Path | None = None,
    progress: Callable[[str], None] | None = None,
    params_file: str | Path | None = None,
    speed_mps: float = 1.0,
    timing_runs: bool = True,
) -> list[dict[str, Any]]:
    """Rows ``route`` x ``variant`` with the distributions of :data:`METRICS` (module docstring).

    Trial ``k`` of every route uses seed ``seed + k`` for the sensors and the
    localizers. Besides the contract rows (:data:`VARIANTS`, default
    parameters) it adds the :data:`TUNED_VARIANTS` rows when asked for, and
    with ``timing_runs`` one building trial of AMCL held at 2000 particles
    (variants ``*_2000p``) and one of the scan matcher alone
    (``D_scan_matcher_solo``). The static route's trial ``k`` stands at the
    scenario's ``k``-th start pose (cyclically), so that its statistics cover
    several places. Rows also carry ``trials``, ``path_m``,
    ``nees_dof`` (3), the fraction of updates per constraint ``modes`` and
    the AMCL ``particles`` distribution. With ``report_dir`` it writes
    ``localization_samples.npz`` (every sample) and the box plots drawn from it.
    The trials are :func:`localization_units`, each run by :func:`run_localization_unit`.
    """
    if trials < 1:
        raise ValueError("trials: must be >= 1")
    check_localization_rows(routes, variants)
    params = load_localization_params(params_file)
    grid = load_localization_grid(scenario, seed=seed)
    units = localization_units(trials, routes=routes, variants=variants, timing_runs=timing_runs)
    results: list[dict[str, Any]] = []
    for unit in units:
        res = run_localization_unit(
            scenario, unit, grid=grid, params=params, seed=seed, variants=variants, speed_mps=speed_mps
        )
        results.append(res)
        if progress is not None:
            progress(describe_localization_unit(unit, trials, res))
    rows, samples = localization_rows(units, results, trials=trials, variants=variants)
    if report_dir is not None:
        write_localization_report(Path(report_dir), samples, scenario.id)
    return rows


def write_localization_report(
    folder: Path, samples: Mapping[tuple[str, str], _Samples], scenario_id: str
) -> list[Path]:
    """Write ``localization_samples.npz`` (every sample, keys ``route/variant/metric``) and
    draw the box plots from that file; returns the files written."""
    folder.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, F64] = {}
    for (route, variant), smp in samples.items():
        for m in METRICS:
            arrays[f"{route}/{variant}/{m}"] = np.asarray(getattr(smp, m), dtype=np.float64)
    npz = folder / "localization_samples.npz"
    np.savez_compressed(npz, allow_pickle=False, **arrays)
    return [npz, *plot_localization_boxes(npz, folder, title=scenario_id)]


_PLOTTED = (
    ("pos_err_cm", "position error (cm)"),
    ("yaw_err_deg", "|yaw error| (deg)"),
    ("cov_xx", "cov xx (m²)"),
    ("cov_yy", "cov yy (m²)"),
    ("cov_yawyaw", "cov yaw (rad²)"),
    ("nees", "NEES / dof"),
)


def plot_localization_boxes(npz: Path, folder: Path, *, title: str = "") -> list[Path]:
    """One figure per route (``localization_<route>.png``), like the thesis's figures 31-45:
    box plots per variant of the true errors, the published covariances (log scale) and NEES."""
    with np.load(npz) as npz_file:  # NpzFile keeps the file open until closed
        data = {k: npz_file[k] for k in npz_file.files}
    keys = list(data)
    routes = sorted({k.split("/")[0] for k in keys}, key=lambda r: ROUTES.index(r) if r in ROUTES else 99)
    out: list[Path] = []
    for route in routes:
        variants = [v for v in ALL_VARIANTS if f"{route}/{v}/pos_err_cm" in data]
        fig, axes = plt.subplots(1, len(_PLOTTED), figsize=(3.2 * len(_PLOTTED), 4.2))
        for ax, (metric, label) in zip(axes, _PLOTTED, strict=True):
            series = [np.abs(data[f"{route}/{v}/{metric}"]) for v in variants]
            ok = [s[np.isfinite(s) & (s > 0)] if metric.startswith(("cov", "nees")) else s for s in series]
            ax.boxplot(
                [s if s.size else np.array([np.nan]) for s in ok],
                showfliers=False,
                whis=(5, 95),
            )
            ax.set_xticks(range(1, len(variants) + 1))
            ax.set_xticklabels(
                [v.replace("_amcl", "").replace("_scan_matcher", "") for v in variants], rotation=60
            )
            ax.set_title(label, fontsize=9)
            if metric.startswith(("cov", "nees")):
                ax.set_yscale("log")
            if metric == "nees":
                ax.axhspan(0.5, 2.0, color="tab:green", alpha=0.15)
            ax.grid(alpha=0.3)
        fig.suptitle(f"{title} localization, route {route} (whiskers p5-p95)")
        fig.tight_layout()
        path = folder / f"localization_{route}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        out.append(path)
    return out
