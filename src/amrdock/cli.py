"""``amrdock`` command line: parse, call one library function, map errors to exit codes."""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from amrdock import __version__
from amrdock.errors import AmrdockError, ConfigError

if TYPE_CHECKING:
    from amrdock.live.attach import LiveOptions

__all__ = ["main"]

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
EXIT_TERMINATED = 128 + signal.SIGTERM  # 143, as a shell reports a process ended by SIGTERM


def _non_negative_seed(seed: int | None) -> None:
    if seed is not None and seed < 0:
        raise ConfigError("<command line>", "--seed", f"must be >= 0 (got {seed})")


def _add_bench(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from amrdock.eval.experiments import experiment_names

    p = sub.add_parser("bench", help="run a benchmark (contract: BENCHMARKS.md)")
    p.add_argument("experiment", choices=experiment_names())
    p.add_argument("--trials", type=int, default=None, help="default: the experiment's")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        help="trials in K worker processes (timings are then not comparable)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in the trials file (same configuration), skipping finished trials",
    )
    p.add_argument("--scenario", default=None, help="built-in id or scenario YAML path")
    p.add_argument("--json", type=Path, default=None, help="write the result document here")
    p.add_argument("--report", type=Path, default=None, help="folder for figures")
    p.add_argument(
        "--params", type=Path, default=None, help="ROS 2 parameter file or built-in id (thesis, amr-v1)"
    )
    p.add_argument("--data", type=Path, default=None, help="dataset folder (csail: mit_csail_2d)")
    p.add_argument(
        "--baseline-trials",
        type=int,
        default=None,
        help="docking: run the baseline controllers on only the first K trials of each condition",
    )
    p.add_argument(
        "--only",
        default=None,
        help="docking, faults, relocalization: comma-separated conditions / methods / faults to run",
    )


def _add_live_flags(p: argparse.ArgumentParser) -> None:
    """``--live``, ``--live-host``, ``--live-port``: serve the run to Foxglove (WebSocket)."""
    p.add_argument(
        "--live", action="store_true", help="serve the run live to Foxglove (WebSocket), at real time"
    )
    p.add_argument("--live-host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--live-port", type=int, default=8765, help="port (default 8765; 0: any free port)")


def _live_options(a: argparse.Namespace) -> LiveOptions | None:
    """The demo's ``LiveOptions`` for ``--live`` (``None`` without it); prints where to connect."""
    if not a.live:
        return None
    from amrdock.live.attach import LiveOptions
    from amrdock.live.layout import layout_path

    def ready(url: str) -> None:
        print(f"amrdock demo: live view at {url} (Foxglove: Open connection -> Foxglove WebSocket)")
        print(f"  layout: {layout_path()}", flush=True)

    return LiveOptions(host=a.live_host, port=a.live_port, on_ready=ready)


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="amrdock", description=__doc__)
    ap.add_argument("--version", action="version", version=f"amrdock {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("demo", help="the flagship run in simulation, with pictures")
    p.add_argument("--scenario", default="warehouse-v1")
    p.add_argument("--start", default="building_far_left", help="a start pose of the scenario")
    p.add_argument(
        "--params", type=Path, default=None, help="stack parameter file or built-in id (default amr-v1)"
    )
    p.add_argument("--out", type=Path, default=Path("demo_out"))
    p.add_argument("--record", type=Path, default=None, help="write a rosbag2 MCAP bag directory")
    p.add_argument(
        "--camera-format",
        choices=["raw", "jpeg", "png"],
        default="raw",
        help="camera in the bag: raw rgb8 Image or CompressedImage (/camera/image_raw/compressed)",
    )
    p.add_argument("--no-markers", action="store_true", help="no /markers/* MarkerArray topics in the bag")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--no-camera", action="store_true")
    _add_live_flags(p)

    p = sub.add_parser("map", help="maps of scenarios")
    msub = p.add_subparsers(dest="map_command", required=True)
    e = msub.add_parser("export", help="write a nav2 map_server map (PGM + YAML)")
    e.add_argument("--scenario", required=True)
    e.add_argument("--resolution", type=float, default=0.05)
    e.add_argument("out", type=Path)

    p = sub.add_parser("urdf", help="write the robot's URDF")
    p.add_argument("--robot", default="amr-v1")
    p.add_argument("out", type=Path, nargs="?", default=None, help="default: standard output")

    p = sub.add_parser(
        "localize",
        help="calibrate the odometry of a CARMEN log and run a localizer over it on a nav2 map",
    )
    p.add_argument("--carmen", type=Path, required=True, help="raw CARMEN log (.clf or .log[.gz])")
    p.add_argument("--map", type=Path, default=None, help="nav2 map YAML (without: calibration only)")
    p.add_argument("--json", type=Path, default=None, help="write the result here (needs --map)")
    p.add_argument("--reference", type=Path, default=None, help="corrected log of the same run, to score")
    p.add_argument("--localizer", choices=["amcl", "scan_matcher"], default="amcl")
    p.add_argument(
        "--params", type=Path, default=None, help="ROS 2 parameter file or built-in id (thesis, amr-v1)"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--odom-time-offset", type=float, default=0.0, help="s; odometry read at scan stamp + offset"
    )
    p.add_argument("--measurements", choices=["all", "held_out"], default="all")
    p.add_argument(
        "--write-params",
        type=Path,
        default=None,
        help="write --params with the values the log's calibration asks for (pass it back with --params)",
    )
    p.add_argument(
        "--apply", action="store_true", help="localize with the fitted parameters and the measured latency"
    )
    p.add_argument("--no-calibrate", action="store_true", help="skip the odometry calibration and its checks")

    p = sub.add_parser("scenario", help="list or check scenarios")
    p.add_argument("scenario", nargs="?", default=None, help="check this id or file")

    _add_bench(sub)
    _add_ros(sub)
    _add_bag(sub)
    _add_teach(sub)
    return ap


def _add_teach(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "teach", help="commission a dock (teach-in) in simulation; write its taught observation"
    )
    p.add_argument("--scenario", required=True)
    p.add_argument("--dock", default=None, help="dock id (default: the scenario's first)")
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        help="taught-docks YAML (an existing one gets this dock added/replaced)",
    )
    p.add_argument(
        "--params", type=Path, default=None, help="stack parameter file or built-in id (default amr-v1)"
    )
    p.add_argument("--seed", type=int, default=0)


def _cmd_teach(a: argparse.Namespace) -> int:
    import math

    from amrdock.config.paths import prepare_new_path
    from amrdock.config.scenario import load_scenario
    from amrdock.docking.teach import TaughtDocks, load_taught_docks, taught_docks_yaml
    from amrdock.eval.teach import teach_dock
    from amrdock.stack.config import load_stack_config

    _non_negative_seed(a.seed)
    sc = load_scenario(a.scenario)
    dock = sc.dock(a.dock).id
    config = load_stack_config(a.params or "amr-v1")
    docks = dict(load_taught_docks(a.out).docks) if a.out.exists() else {}
    if not docks:
        prepare_new_path(a.out, key="--out", what="taught-docks file")
    res = teach_dock(sc, dock, config=config, seed=a.seed)
    docks[dock] = res.taught
    a.out.write_text(taught_docks_yaml(TaughtDocks(docks)))
    t, s = res.taught.contact_in_base, res.taught.spread
    print(f"amrdock teach: {sc.id} dock {dock}: contact as perceived at the true contact, in base_footprint")
    print(
        f"  taught  x {1000 * t[0]:+.2f} mm  y {1000 * t[1]:+.2f} mm  yaw {math.degrees(t[2]):+.3f} deg"
        f"   ({res.taught.frames} frames; spread at the contact {1000 * s[0]:.2f} / {1000 * s[1]:.2f} mm,"
        f" {math.degrees(s[2]):.3f} deg)"
    )
    if res.at_contact is not None:
        c = res.at_contact.contact_in_base
        print(
            f"  the contact's view alone: x {1000 * c[0]:+.2f} mm  y {1000 * c[1]:+.2f} mm"
            f"  yaw {math.degrees(c[2]):+.3f} deg ({res.at_contact.frames} frames)"
        )
    print(f"  wrote {a.out} (use it as docking_server.taught_file)")
    return EXIT_OK


def _cmd_demo(a: argparse.Namespace) -> int:
    from amrdock.config.paths import prepare_new_path, prepare_output_dir
    from amrdock.config.scenario import load_scenario
    from amrdock.eval.demo import run_demo
    from amrdock.eval.viz import CameraFormat
    from amrdock.stack.config import load_stack_config

    _non_negative_seed(a.seed)
    sc = load_scenario(a.scenario)
    config = load_stack_config(a.params or "amr-v1")
    prepare_output_dir(a.out, key="--out")  # outputs are checked before the run, not after it
    if a.record is not None:
        prepare_new_path(a.record, key="--record", what="recording")
    res = run_demo(
        sc, start=a.start, out_dir=a.out, record=a.record, seed=a.seed, camera=not a.no_camera, config=config,
        camera_format=CameraFormat(a.camera_format), markers=not a.no_markers, live=_live_options(a),
    )  # fmt: skip
    print(f"amrdock demo: {res.scenario}, {res.start} -> the dock, the stack driving itself")
    outcome = "succeeded" if res.succeeded else f"{res.status} (code {res.error_code}: {res.error_msg})"
    print(
        f"  navigation {outcome} in {res.nav_time_s:.1f} s (time-optimal bound {res.bound_s:.1f} s)"
        f"   plan {res.plan_m:.1f} m, driven {res.path_m:.1f} m, replans {res.replans}"
    )
    print(
        f"  final true error at the staging pose: {res.final_pos_err_cm:.2f} cm,"
        f" {res.final_yaw_err_deg:.2f} deg   collisions: {res.collisions}"
        f"   protective stops: {res.protective_stops}"
    )
    e = res.localization_err_cm
    if e["n"]:
        stats = f"p50 {e['p50']:.2f} cm, p95 {e['p95']:.2f} cm, max {e['max']:.2f} cm"
        print(f"  localization (scan matcher) vs truth: {stats}")
    if res.dock_err_mm is not None and res.dock_err_deg is not None:
        print(
            f"  dock contact as the stack believes it (markers + localization) vs truth: "
            f"{res.dock_err_mm:.1f} mm, {res.dock_err_deg:.2f} deg"
        )
    d = res.docking
    if d is not None:
        outcome = "docked" if d.succeeded else f"{d.status} (code {d.error_code}: {d.error_msg})"
        phases = ", ".join(f"{k.lower()} {v:.1f} s" for k, v in d.phases_s.items())
        print(
            f"  DockRobot: {outcome}, code {d.error_code}, retries {d.retries};"
            f" phases from the goal: {phases}"
        )
        print(
            f"  staging to docked: {d.staging_to_docked_s:.2f} s   true final error in the dock frame:"
            f" x {d.err_x_mm:+.2f} mm, y {d.err_y_mm:+.2f} mm, yaw {d.err_yaw_deg:+.3f} deg"
        )
        print(f"  battery: {'charging' if d.charging else 'not charging'} at {d.current_a:+.1f} A")
    print(
        f"  sim time {res.sim_time_s:.1f} s, wall {res.wall_time_s:.1f} s"
        f" (x{res.sim_time_s / max(res.wall_time_s, 1e-9):.1f})"
    )
    print(f"  overview: {res.overview_png}" + (f"   camera: {res.camera_png}" if res.camera_png else ""))
    if res.bag is not None:
        print(f"  bag: {res.bag} ({sum(res.message_counts.values())} messages)")
    docked = res.docking is None or res.docking.succeeded
    return EXIT_OK if res.succeeded and docked and res.collisions == 0 else EXIT_ERROR


def _cmd_map(a: argparse.Namespace) -> int:
    from amrdock.config.paths import prepare_output_file
    from amrdock.config.scenario import load_scenario
    from amrdock.description import load_robot
    from amrdock.maps.io import YAML_SUFFIXES, check_map_size, save_map
    from amrdock.sim.mapping import world_map
    from amrdock.sim.world import build_world

    sc = load_scenario(a.scenario)
    check_map_size(sc.world.size, a.resolution, file="<command line>", key="--resolution")
    prepare_output_file(a.out, key="OUT", suffixes=YAML_SUFFIXES)
    prepare_output_file(a.out.with_suffix(".pgm"), key="OUT (its .pgm)")
    grid = world_map(build_world(sc, load_robot(sc.robot)), sc.world.size, resolution_m=a.resolution)
    out = save_map(grid, a.out)
    rows, cols = grid.shape
    print(f"wrote {out} and {out.with_suffix('.pgm')} ({cols} x {rows} cells, {a.resolution} m)")
    return EXIT_OK


def _cmd_urdf(a: argparse.Namespace) -> int:
    from amrdock.config.paths import prepare_output_file
    from amrdock.description import load_robot, to_urdf

    text = to_urdf(load_robot(a.robot))
    if a.out is None:
        sys.stdout.write(text)
    else:
        prepare_output_file(a.out, key="OUT").write_text(text, encoding="utf-8")
        print(f"wrote {a.out}")
    return EXIT_OK


def _cmd_localize(a: argparse.Namespace) -> int:
    import math
    import tempfile

    from amrdock.config.paths import prepare_output_file
    from amrdock.eval.localize_carmen import calibrate_run, localize_carmen, write_params_file
    from amrdock.eval.report import write_document

    _non_negative_seed(a.seed)
    if not math.isfinite(a.odom_time_offset):
        raise ConfigError(
            "<command line>", "--odom-time-offset", f"must be finite (got {a.odom_time_offset})"
        )
    if (a.map is None) != (a.json is None):
        raise ConfigError(
            "<command line>", "--json" if a.map is not None else "--map", "--map and --json go together"
        )
    if a.no_calibrate and (a.apply or a.write_params is not None):
        raise ConfigError(
            "<command line>", "--no-calibrate", "--apply and --write-params need the calibration"
        )
    if a.map is None and a.no_calibrate:
        raise ConfigError("<command line>", "--map", "nothing to do: give --map and --json, or calibrate")
    if a.json is not None:
        prepare_output_file(a.json, key="--json")
    if a.write_params is not None:
        prepare_output_file(a.write_params, key="--write-params", suffixes=(".yaml", ".yml"))
    params, offset = a.params, a.odom_time_offset
    report = None
    if not a.no_calibrate:
        report = calibrate_run(
            a.carmen,
            map_yaml=a.map,
            reference=a.reference,
            params_file=a.params,
            odom_time_offset_s=offset,
            seed=a.seed,
        )
        print(report.calibration.summary())
        if report.start_score == report.start_score:  # not nan
            print(f"  scan matcher score at the initial pose: {report.start_score:.3f}")
        for w in report.warnings:
            print(f"WARNING: {w.message}", file=sys.stderr)
        if not report.calibration.ok:
            print("no odometry calibration: too few scan pairs matched (no parameter checked)")
        elif not report.warnings:
            print("the parameters fit the log")
        lat = report.calibration.latency_s.value
        header = (
            f"amrdock localize --carmen {a.carmen}: parameters fitted to the log\n"
            + report.calibration.summary()
            + ("" if math.isnan(lat) else f"\nlatency: pass --odom-time-offset {lat:.3f} (not a parameter)")
        )
        if a.write_params is not None:
            write_params_file(report.overrides, a.write_params, base=a.params, header=header)
            print(f"wrote {a.write_params} (use it with --params)")
        if a.apply:
            tmp = Path(tempfile.mkdtemp(prefix="amrdock-localize-")) / "fitted.yaml"
            params = write_params_file(report.overrides, tmp, base=a.params, header=header)
            offset = report.calibration.latency_applied_s
            print(f"applying the fitted parameters and an odometry time offset of {offset:.3f} s")
    if a.map is None:
        return EXIT_OK
    doc = localize_carmen(
        a.carmen,
        a.map,
        reference=a.reference,
        localizer=a.localizer,
        params_file=params,
        seed=a.seed,
        odom_time_offset_s=offset,
        measurements=a.measurements,
    )
    if report is not None:
        doc.update(report.as_dict())
        doc["applied"] = bool(a.apply)
    write_document(doc, a.json)
    line = f"{doc['localizer']}: {doc['scans_used']} scans"
    if "pos_err_m" in doc:
        e = doc["pos_err_m"]
        line += f", error vs reference p50 {100 * e['p50']:.1f} cm / p95 {100 * e['p95']:.1f} cm"
    print(f"{line}; wrote {a.json}")
    return EXIT_OK


def _cmd_scenario(a: argparse.Namespace) -> int:
    from amrdock.config.scenario import BUILTIN_SCENARIOS, load_scenario

    ids = [a.scenario] if a.scenario else list(BUILTIN_SCENARIOS)
    for i in ids:
        sc = load_scenario(i)
        routes = ", ".join(sc.routes)
        print(f"{sc.id}: {sc.description} ({len(sc.starts)} starts, {len(sc.docks)} docks, routes: {routes})")
    return EXIT_OK


def _cmd_bench(a: argparse.Namespace) -> int:
    from amrdock.eval.experiments import default_trials_path, get_experiment, make_config, run_experiment
    from amrdock.eval.report import format_table, write_document

    def progress(msg: str) -> None:
        print(f"  .. {msg}", file=sys.stderr, flush=True)

    exp = get_experiment(a.experiment)
    config = make_config(
        exp,
        trials=a.trials,
        seed=a.seed,
        scenario=a.scenario,
        params=a.params,
        data=a.data,
        report=a.report,
        baseline_trials=a.baseline_trials,
        only=a.only,
    )
    if a.workers < 1:
        raise ConfigError("<command line>", "--workers", f"must be >= 1 (got {a.workers})")
    if a.workers > 1:
        print(f"note: --workers {a.workers}: timings are not comparable with one worker", file=sys.stderr)
    from amrdock.config.paths import prepare_output_dir, prepare_output_file

    if a.json is not None:  # outputs are checked before the run: a run is never lost at its end
        prepare_output_file(a.json, key="--json")
    if a.report is not None:
        prepare_output_dir(a.report, key="--report")
    trials_path = default_trials_path(exp.name, a.json)
    prepare_output_file(trials_path, key="--json (its trials file)" if a.json else "trials file")
    progress(f"trials stream to {trials_path}")
    doc = run_experiment(
        config,
        trials_path=trials_path,
        resume=a.resume,
        workers=a.workers,
        report_dir=a.report,
        progress=progress,
    )
    if a.json is not None:  # write first: a table bug must not lose a measurement
        print(f"wrote {write_document(doc, a.json)}")
    print(format_table(doc))
    return EXIT_OK


def _add_ros(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("ros", help="ROS 2 (needs the ROS venv: make ros)")
    rsub = p.add_subparsers(dest="ros_command", required=True)
    s = rsub.add_parser("sim", help="the simulator as a ROS 2 robot (/clock, scans, odom, camera, tf)")
    s.add_argument("--scenario", default="warehouse-v1", help="built-in id or scenario YAML path")
    s.add_argument("--seed", type=int, default=None)
    s.add_argument("--start", default=None, help="a start name of the scenario")
    s.add_argument("--rate", type=float, default=1.0, help="real-time factor (default 1.0)")
    s.add_argument("--fast", action="store_true", help="as fast as possible")
    s.add_argument("--no-camera", action="store_true")
    s.add_argument("--duration", type=float, default=0.0, help="stop after this much sim time (s)")
    s.add_argument("--no-odom-tf", action="store_true", help="no /tf odom -> base_footprint")
    s.add_argument("--no-ground-truth", action="store_true", help="no /ground_truth/* topics")
    s.add_argument("--wait-for-subscriber", metavar="TOPIC", default=None, help="start once TOPIC is read")
    _add_live_flags(s)
    s.add_argument("--start-pose", default=None, metavar="X,Y,YAW_DEG", help="start in map, or 'staging'")
    s.add_argument("--record", default=None, metavar="DIR", help="also write a rosbag2 MCAP (our recorder)")
    # prefix "+": every argument, --help included, is left to amrdock_ros.stack_node
    k = rsub.add_parser("stack", help="the stack as ROS 2 nodes (amrdock_ros stack)", prefix_chars="+")
    k.add_argument("stack_args", nargs=argparse.REMAINDER, help="passed to amrdock_ros.stack_node")


def _add_bag(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("bag", help="inspect, export and plot rosbag2 bags (ours or a real robot's)")
    bsub = p.add_subparsers(dest="bag_command", required=True)
    i = bsub.add_parser("info", help="topics, types, counts, rates, duration")
    i.add_argument("bag", type=Path)
    c = bsub.add_parser("to-csv", help="one CSV per topic, fields flattened (like ros2bag_convert)")
    c.add_argument("bag", type=Path)
    c.add_argument("--topic", action="append", default=None, help="repeat for several (default: all)")
    c.add_argument("--out", type=Path, required=True, help="output folder")
    c.add_argument("--max-array", type=int, default=1024, help="longer arrays become one summary column")
    g = bsub.add_parser("plot", help="covariance, true error, dock pose spread, trajectory (PNG)")
    g.add_argument("bag", type=Path)
    g.add_argument("--out", type=Path, required=True, help="output folder")
    g.add_argument("--pose-topic", default=None, help="the localizer's pose (default: found in the bag)")


def _cmd_bag(a: argparse.Namespace) -> int:
    from amrdock.eval.bag_tools import bag_plot, bag_to_csv, format_info
    from amrdock.runtime.bag_read import bag_summary

    if a.bag_command == "info":
        print(format_info(bag_summary(a.bag)))
    elif a.bag_command == "to-csv":
        for topic, (path, rows) in bag_to_csv(a.bag, a.out, a.topic, max_array=a.max_array).items():
            print(f"{topic}: {rows} rows -> {path}")
    else:
        rep = bag_plot(a.bag, a.out, pose_topic=a.pose_topic)
        print(f"localizer pose topic: {rep.pose_topic or 'none found'}")
        for path in rep.written:
            print(f"wrote {path}")
        for why in rep.skipped:
            print(f"skipped {why}")
    return EXIT_OK


def _ros_python() -> Path:
    """The ROS venv's python: this one if it is the ROS venv, else ``$AMRDOCK_ROS_VENV`` or the
    checkout's ``.venv-ros`` (rclpy lives only there, never in ``amrdock``)."""
    here = Path(sys.prefix)
    if (here / ".amrdock_ros").exists():
        return Path(sys.executable)
    root = Path(__file__).resolve().parents[2]
    venv = Path(os.environ.get("AMRDOCK_ROS_VENV", root / ".venv-ros"))
    py = venv / "bin" / "python"
    if not (py.exists() and (venv / ".amrdock_ros").exists()):
        raise AmrdockError(f"no ROS 2 venv at {venv}: run `make ros` in {root} (or set AMRDOCK_ROS_VENV)")
    return py


def _cmd_ros(a: argparse.Namespace) -> int:
    py = _ros_python()
    if a.ros_command == "stack":
        sys.stdout.flush()
        os.execv(str(py), [str(py), "-m", "amrdock_ros.stack_node", *a.stack_args])
    argv = [str(py), "-m", "amrdock_ros.sim_node", "--scenario", a.scenario, "--rate", str(a.rate)]
    argv += ["--duration", str(a.duration)]
    argv += [] if a.seed is None else ["--seed", str(a.seed)]
    argv += [] if a.start is None else ["--start", a.start]
    argv += [] if a.wait_for_subscriber is None else ["--wait-for-subscriber", a.wait_for_subscriber]
    argv += [] if a.start_pose is None else ["--start-pose", a.start_pose]
    argv += [] if a.record is None else ["--record", a.record]
    flags = {"--fast": a.fast, "--no-camera": a.no_camera, "--no-odom-tf": a.no_odom_tf}
    flags["--no-ground-truth"] = a.no_ground_truth
    flags["--live"] = a.live
    argv += ["--live-host", a.live_host, "--live-port", str(a.live_port)] if a.live else []
    argv += [f for f, on in flags.items() if on]
    sys.stdout.flush()
    os.execv(argv[0], argv)  # the ROS venv's python re-executes itself (its .pth) anyway


COMMANDS = {
    "demo": _cmd_demo,
    "map": _cmd_map,
    "urdf": _cmd_urdf,
    "scenario": _cmd_scenario,
    "bench": _cmd_bench,
    "localize": _cmd_localize,
    "ros": _cmd_ros,
    "bag": _cmd_bag,
    "teach": _cmd_teach,
}


class _Terminated(KeyboardInterrupt):
    """SIGTERM (``docker stop``, ``timeout``, CI), raised in the main thread as Ctrl-C is, so
    that every ``with`` block unwinds: a recording gets its footer and metadata."""


def _on_sigterm(_signum: int, _frame: object) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # a second SIGTERM must not cut the cleanup short
    raise _Terminated


def _install_sigterm() -> object:
    """Install :func:`_on_sigterm`; returns the previous handler (``None``: not the main thread)."""
    try:
        return signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread (main() called from a worker thread)
        return None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``amrdock`` console script."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    args = _parser().parse_args(argv)
    previous = _install_sigterm()
    try:
        return COMMANDS[args.command](args)
    except AmrdockError as exc:
        print(f"amrdock: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except _Terminated:
        print("amrdock: terminated (SIGTERM)", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print("amrdock: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:  # the environment (disk full, a file vanished), never a traceback
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"amrdock: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_ERROR
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)  # type: ignore[arg-type]


if __name__ == "__main__":
    raise SystemExit(main())
