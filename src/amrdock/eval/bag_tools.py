"""``amrdock bag``: info, CSV export and the thesis's figures from any rosbag2 bag.

They read standard topics only, so a bag from ``amrdock demo --record``, from
``amrdock ros sim`` or from a real robot works the same:

* the localizer's pose (``/amcl_pose``, ``/localization_pose`` or any
  ``PoseWithCovarianceStamped`` ``*_pose`` but ``/initialpose`` and ``/dock_pose``);
* ``/ground_truth/odom`` (simulation only: a real robot's bag has none, and the
  truth-based figures are skipped and said so);
* ``/dock_pose`` (the filtered dock contact), ``/tf`` (``map -> odom -> base_footprint``),
  ``/tf_static`` (``dock_contact``) and ``/map``.

Reading is :mod:`amrdock.runtime.bag_read` (rosbags stays in runtime); this
module flattens and plots.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from amrdock.errors import BagError
from amrdock.geometry.se2 import SE2, wrap_angle
from amrdock.runtime.bag_read import BagSummary, bag_summary, read_messages

__all__ = ["PlotReport", "bag_plot", "bag_to_csv", "flatten", "format_info"]

POSE_TYPE = "geometry_msgs/msg/PoseWithCovarianceStamped"
TRUTH_TOPIC = "/ground_truth/odom"
DOCK_POSE_TOPIC = "/dock_pose"
NOT_LOCALIZER = ("/initialpose", DOCK_POSE_TOPIC)
Scalar = int | float | str | bool


# ------------------------------------------------------------------ info
def _iso(t_ns: int) -> str:
    return (
        datetime.fromtimestamp(t_ns * 1e-9, tz=UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")
    )


def format_info(s: BagSummary) -> str:
    """``ros2 bag info``-like text: storage, compression, size, span and one line per topic."""
    lines = [
        f"bag:         {s.path}",
        f"storage:     {s.storage} ({'chunks ' + s.compression if s.compression else 'uncompressed'})",
        f"size:        {s.size_bytes / 1e6:.1f} MB",
        f"duration:    {s.duration_s:.3f} s",
        f"start:       {_iso(s.start_ns)}",
        f"end:         {_iso(s.end_ns)}",
        f"messages:    {s.message_count}",
        f"topics:      {len(s.topics)}",
    ]
    width = max((len(t.name) for t in s.topics), default=0)
    twidth = max((len(t.msgtype) for t in s.topics), default=0)
    for t in s.topics:
        rate = f"{t.rate_hz:8.2f} Hz" if t.rate_hz is not None else " " * 11
        lines.append(f"  {t.name:<{width}}  {t.msgtype:<{twidth}}  {t.count:>7}  {rate}")
    return "\n".join(lines)


# ------------------------------------------------------------------ CSV
def flatten(data: Mapping[str, object], *, max_array: int = 1024, prefix: str = "") -> dict[str, Scalar]:
    """One message's fields as CSV columns, ros2bag_convert style: nested names joined with
    ``.`` (``pose.pose.position.x``), sequence elements numbered (``pose.covariance.0``);
    sequences longer than ``max_array`` (images, clouds) become one ``<N values>`` column."""
    out: dict[str, Scalar] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, max_array=max_array, prefix=f"{name}."))
        elif isinstance(value, np.ndarray | list | tuple):
            seq = list(value.reshape(-1)) if isinstance(value, np.ndarray) else list(value)
            if len(seq) > max_array:
                out[name] = f"<{len(seq)} values>"
                continue
            for i, v in enumerate(seq):
                if isinstance(v, Mapping):
                    out.update(flatten(v, max_array=max_array, prefix=f"{name}.{i}."))
                else:
                    out[f"{name}.{i}"] = v.item() if isinstance(v, np.generic) else v
        elif isinstance(value, np.generic):
            out[name] = value.item()
        elif isinstance(value, int | float | str | bool):
            out[name] = value
        else:
            out[name] = str(value)
    return out


def _csv_name(topic: str) -> str:
    return topic.strip("/").replace("/", "__") + ".csv"


def bag_to_csv(
    bag: str | Path, out_dir: Path, topics: Sequence[str] | None = None, *, max_array: int = 1024
) -> dict[str, tuple[Path, int]]:
    """Write one CSV per topic (``/a/b`` -> ``a__b.csv``) into ``out_dir``: columns ``time_ns``
    (log time, ns since 1970) and ``time_s`` (the same in s), then the flattened fields
    (:func:`flatten`); rows whose sequences are shorter leave the extra columns empty.

    Returns:
        topic -> (file, rows).
    """
    rows: dict[str, list[dict[str, Scalar]]] = {}
    for m in read_messages(bag, topics):
        row: dict[str, Scalar] = {"time_ns": m.log_time_ns, "time_s": f"{m.log_time_ns * 1e-9:.9f}"}
        row.update(flatten(m.data, max_array=max_array))
        rows.setdefault(m.topic, []).append(row)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: dict[str, tuple[Path, int]] = {}
    for topic in topics if topics is not None else sorted(rows):
        recs = rows.get(topic, [])
        columns: dict[str, None] = {}
        for r in recs:
            columns.update(dict.fromkeys(r))
        path = out_dir / _csv_name(topic)
        with path.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(columns), restval="")
            writer.writeheader()
            writer.writerows(recs)
        written[topic] = (path, len(recs))
    return written


# ------------------------------------------------------------------ series from plain messages
def _get(d: object, dotted: str) -> object:
    for k in dotted.split("."):
        assert isinstance(d, Mapping)
        d = d[k]
    return d


def _stamp_ns(d: Mapping[str, object]) -> int:
    st = _get(d, "header.stamp")
    assert isinstance(st, Mapping)
    return int(st["sec"]) * 1_000_000_000 + int(st["nanosec"])


def _yaw(q: object) -> float:
    assert isinstance(q, Mapping)
    x, y, z, w = (float(q[k]) for k in ("x", "y", "z", "w"))
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _pose_xyyaw(pose: object) -> tuple[float, float, float]:
    p = _get(pose, "position")
    assert isinstance(p, Mapping)
    return float(p["x"]), float(p["y"]), _yaw(_get(pose, "orientation"))


@dataclass
class _Series:
    """Poses over time: stamps (ns) ``(N,)``, ``xyyaw`` ``(N, 3)`` (m, m, rad) and covariance
    diagonals ``(N, 3)`` (m², m², rad²) when the messages carry them."""

    frame: str = ""
    t_ns: list[int] = field(default_factory=list)
    xyyaw: list[tuple[float, float, float]] = field(default_factory=list)
    var: list[tuple[float, float, float]] = field(default_factory=list)

    def arrays(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        return np.asarray(self.t_ns, dtype=np.int64), np.asarray(self.xyyaw, dtype=np.float64).reshape(-1, 3)


def _pose_topics(s: BagSummary) -> list[str]:
    return [
        t.name
        for t in s.topics
        if t.msgtype == POSE_TYPE and t.name.endswith("_pose") and t.name not in NOT_LOCALIZER and t.count
    ]


@dataclass
class _Run:
    pose: _Series = field(default_factory=_Series)
    truth: _Series = field(default_factory=_Series)
    dock: _Series = field(default_factory=_Series)
    tf_path: _Series = field(default_factory=_Series)
    docks: dict[str, tuple[float, float, float]] = field(default_factory=dict)  # frame -> pose in map


def _read_run(bag: str | Path, s: BagSummary, pose_topic: str | None) -> _Run:
    run = _Run()
    want = [t for t in (pose_topic, TRUTH_TOPIC, DOCK_POSE_TOPIC, "/tf", "/tf_static") if t and s.topic(t)]
    map_odom: SE2 | None = None
    for m in read_messages(bag, want):
        d = m.data
        if m.topic in (pose_topic, DOCK_POSE_TOPIC):
            series = run.pose if m.topic == pose_topic else run.dock
            series.frame = str(_get(d, "header.frame_id"))
            series.t_ns.append(_stamp_ns(d))
            series.xyyaw.append(_pose_xyyaw(_get(d, "pose.pose")))
            cov = np.asarray(_get(d, "pose.covariance"), dtype=np.float64).reshape(-1)
            series.var.append((float(cov[0]), float(cov[7]), float(cov[35])))
        elif m.topic == TRUTH_TOPIC:
            run.truth.frame = str(_get(d, "header.frame_id"))
            run.truth.t_ns.append(_stamp_ns(d))
            run.truth.xyyaw.append(_pose_xyyaw(_get(d, "pose.pose")))
        else:
            tfs = d["transforms"]
            assert isinstance(tfs, list)
            for tf in tfs:
                parent, child = str(_get(tf, "header.frame_id")), str(tf["child_frame_id"])
                tr = _get(tf, "transform.translation")
                assert isinstance(tr, Mapping)
                pose = SE2(float(tr["x"]), float(tr["y"]), _yaw(_get(tf, "transform.rotation")))
                if m.topic == "/tf_static":
                    if parent == "map" and child.rsplit("/", 1)[-1] == "dock_contact":
                        run.docks[child] = (pose.x, pose.y, pose.yaw)
                elif (parent, child) == ("map", "odom"):
                    map_odom = pose
                elif (parent, child) == ("odom", "base_footprint") and map_odom is not None:
                    p = map_odom * pose
                    run.tf_path.frame = "map"
                    run.tf_path.t_ns.append(_stamp_ns(tf))
                    run.tf_path.xyyaw.append((p.x, p.y, p.yaw))
    return run


# ------------------------------------------------------------------ figures
@dataclass
class PlotReport:
    """What :func:`bag_plot` wrote and what it skipped, with the reason."""

    pose_topic: str | None
    written: list[Path] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    numbers: dict[str, float] = field(default_factory=dict)


def _boxes(path: Path, title: str, panels: Iterable[tuple[str, NDArray[np.float64]]]) -> Path:
    items = list(panels)
    fig = Figure(figsize=(3.0 * len(items), 4.0), dpi=110)
    for i, (label, values) in enumerate(items):
        ax = fig.add_subplot(1, len(items), i + 1)
        ax.boxplot([values[np.isfinite(values)]], tick_labels=[label], showfliers=True)
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path)
    return path


def _interp_truth(truth: _Series, t_ns: NDArray[np.int64]) -> NDArray[np.float64]:
    """Truth ``(N, 3)`` at ``t_ns`` by linear interpolation (yaw unwrapped); NaN outside its span."""
    tt, tp = truth.arrays()
    out = np.full((t_ns.shape[0], 3), np.nan)
    if tt.shape[0] < 2:
        return out
    ok = (t_ns >= tt[0]) & (t_ns <= tt[-1])
    x = (t_ns[ok] - tt[0]).astype(np.float64)
    base = (tt - tt[0]).astype(np.float64)
    out[ok, 0] = np.interp(x, base, tp[:, 0])
    out[ok, 1] = np.interp(x, base, tp[:, 1])
    out[ok, 2] = np.interp(x, base, np.unwrap(tp[:, 2]))
    return out


def bag_plot(bag: str | Path, out_dir: Path, *, pose_topic: str | None = None) -> PlotReport:
    """The thesis's figures from a recorded run, as PNGs in ``out_dir``:

    * ``covariance.png``: box plots of the localizer's reported σx, σy (cm) and σyaw (deg);
    * ``true_error.png``: box plots of its error against ``/ground_truth/odom`` (x, y,
      position in cm, yaw in deg; the truth interpolated at each pose's stamp);
    * ``dock_pose_spread.png``: the ``/dock_pose`` estimates about their mean (mm, deg, in
      its frame);
    * ``trajectory.png``: the path in ``map`` from ``/tf`` (and the truth, the localizer's
      poses, the dock contacts and ``/map`` when present).

    Figures whose topics are absent are skipped and listed in :attr:`PlotReport.skipped`.

    Raises:
        BagError: no such bag, or ``pose_topic`` given and not in the bag.
    """
    s = bag_summary(bag)
    if pose_topic is not None and s.topic(pose_topic) is None:
        raise BagError(f"{s.path}: no topic {pose_topic}")
    candidates = _pose_topics(s)
    topic = pose_topic or next((t for t in ("/amcl_pose", "/localization_pose") if t in candidates), None)
    topic = topic or (candidates[0] if candidates else None)
    rep = PlotReport(topic)
    out_dir.mkdir(parents=True, exist_ok=True)
    run = _read_run(bag, s, topic)
    has_truth = bool(run.truth.t_ns)

    if run.pose.t_ns:
        var = np.asarray(run.pose.var)
        sd = np.sqrt(np.clip(var, 0.0, None))
        rep.written.append(
            _boxes(
                out_dir / "covariance.png",
                f"{topic}: reported standard deviation (n={len(var)})",
                [
                    ("σx [cm]", 100 * sd[:, 0]),
                    ("σy [cm]", 100 * sd[:, 1]),
                    ("σyaw [deg]", np.degrees(sd[:, 2])),
                ],
            )
        )
    else:
        rep.skipped.append("covariance: no localizer pose topic (PoseWithCovarianceStamped *_pose)")

    if run.pose.t_ns and has_truth:
        t, est = run.pose.arrays()
        truth = _interp_truth(run.truth, t)
        ex, ey = 100 * (est[:, 0] - truth[:, 0]), 100 * (est[:, 1] - truth[:, 1])
        eyaw = np.degrees([wrap_angle(a) for a in est[:, 2] - truth[:, 2]])
        epos = np.hypot(ex, ey)
        rep.numbers.update(
            {"pos_err_p50_cm": float(np.nanmedian(epos)), "pos_err_p95_cm": float(np.nanpercentile(epos, 95))}
        )
        rep.written.append(
            _boxes(
                out_dir / "true_error.png",
                f"{topic} vs {TRUTH_TOPIC} (n={int(np.isfinite(epos).sum())})",
                [("x [cm]", ex), ("y [cm]", ey), ("position [cm]", epos), ("yaw [deg]", np.asarray(eyaw))],
            )
        )
    elif not has_truth:
        rep.skipped.append(f"true_error: no {TRUTH_TOPIC} in the bag (a real robot has no ground truth)")
    else:
        rep.skipped.append("true_error: no localizer pose topic")

    if run.dock.t_ns:
        _, dp = run.dock.arrays()
        mean = dp.mean(axis=0)
        dx, dy = 1000 * (dp[:, 0] - mean[0]), 1000 * (dp[:, 1] - mean[1])
        dyaw = np.degrees(np.unwrap(dp[:, 2]) - np.unwrap(dp[:, 2]).mean())
        fig = Figure(figsize=(10.0, 4.0), dpi=110)
        ax = fig.add_subplot(1, 2, 1)
        ax.scatter(dx, dy, s=6, c=np.arange(len(dx)), cmap="viridis")
        ax.set_xlabel(f"x - mean [mm] ({run.dock.frame})")
        ax.set_ylabel("y - mean [mm]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax2 = fig.add_subplot(1, 2, 2)
        ax2.boxplot([dx, dy, dyaw], tick_labels=["x [mm]", "y [mm]", "yaw [deg]"])
        ax2.grid(True, axis="y", alpha=0.3)
        fig.suptitle(f"{DOCK_POSE_TOPIC}: spread about the mean (n={len(dx)})")
        fig.tight_layout()
        fig.savefig(out_dir / "dock_pose_spread.png")
        rep.written.append(out_dir / "dock_pose_spread.png")
        rep.numbers["dock_spread_xy_std_mm"] = float(np.hypot(dx.std(), dy.std()))
    else:
        rep.skipped.append(f"dock_pose_spread: no {DOCK_POSE_TOPIC} in the bag")

    paths = [
        ("/tf map -> base_footprint", run.tf_path, "tab:blue"),
        (TRUTH_TOPIC, run.truth if run.truth.frame == "map" else _Series(), "black"),
        (str(topic), run.pose if run.pose.frame == "map" else _Series(), "tab:orange"),
    ]
    if any(p.t_ns for _, p, _ in paths):
        fig = Figure(figsize=(7.0, 6.0), dpi=110)
        ax = fig.add_subplot(1, 1, 1)
        for label, series, color in paths:
            if series.t_ns:
                _, xy = series.arrays()
                style = "-" if series is not run.pose else "."
                ax.plot(xy[:, 0], xy[:, 1], style, color=color, label=label, lw=1.0, ms=2)
        for frame, (x, y, yaw) in run.docks.items():
            ax.annotate(
                frame,
                (x, y),
                (x + 0.4 * math.cos(yaw), y + 0.4 * math.sin(yaw)),
                arrowprops={"arrowstyle": "<-"},
            )
            ax.plot([x], [y], "s", color="tab:green")
        ax.set_xlabel("x [m] (map)")
        ax.set_ylabel("y [m] (map)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
        ax.set_title("trajectory")
        fig.tight_layout()
        fig.savefig(out_dir / "trajectory.png")
        rep.written.append(out_dir / "trajectory.png")
    else:
        rep.skipped.append("trajectory: no /tf map -> odom -> base_footprint, ground truth or pose in map")
    return rep
