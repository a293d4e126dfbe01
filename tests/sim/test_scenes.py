"""Scenes compile and step cleanly; sensors are deterministic and geometrically right."""

from __future__ import annotations

import dataclasses
import hashlib
import math

import cv2
import mujoco
import numpy as np
import pytest

from amrdock.config.scenario import BUILTIN_SCENARIOS, Scenario, load_scenario
from amrdock.geometry import SE2
from amrdock.messages import Image, LaserScan, Twist, Vector3
from amrdock.runtime.recorder import bag_typestore, to_ros
from amrdock.sim.driver import RouteDriver
from amrdock.sim.plant import IDEAL_BASE
from amrdock.sim.session import make_session
from amrdock.sim.simulator import SimOptions
from amrdock.sim.world import build_spec, compile_world


def _quiet(sc: Scenario) -> Scenario:
    """The scenario with every sensor noise switched off, on the ideal base."""
    n = sc.noise
    noise = dataclasses.replace(
        n,
        lidar=dataclasses.replace(n.lidar, range_std_m=0.0, dropout_prob=0.0),
        camera=dataclasses.replace(n.camera, pixel_std=0.0),
        odom=dataclasses.replace(n.odom, alpha1=0.0, alpha2=0.0, alpha3=0.0, alpha4=0.0, alpha5=0.0),
        base=IDEAL_BASE,  # the encoders see the gain errors and slips (tests/sim/test_base.py)
    )
    return dataclasses.replace(sc, noise=noise)


@pytest.mark.parametrize("scenario_id", BUILTIN_SCENARIOS)
def test_every_builtin_scene_compiles_and_steps_without_warnings(scenario_id: str) -> None:
    sc = load_scenario(scenario_id)
    session = make_session(sc, options=SimOptions(camera=True))
    try:
        route = next(iter(sc.routes.values()))
        driver = RouteDriver(session.sim, session.bus, route)
        session.scheduler.add(driver, period_ns=driver.period_ns)
        session.scheduler.run_for(1.5)
        d = session.sim.data
        warnings = {mujoco.mjtWarning(i).name: int(d.warning[i].number) for i in range(len(d.warning))}
        assert all(v == 0 for v in warnings.values()), warnings
        assert np.abs(session.sim.true_twist()).max() > 0.1  # the robot actually moved
        assert session.scheduler.ticks["camera"] >= 20
    finally:
        session.close()


def _stream_digest(sc: Scenario, seed: int) -> tuple[str, int]:
    session = make_session(sc, seed=seed, options=SimOptions(camera=True, start="center"))
    ts = bag_typestore()
    h = hashlib.sha256()
    n = [0]

    def tap(topic: str, msg: object, now_ns: int) -> None:
        typename, ros = to_ros(msg)
        h.update(topic.encode())
        h.update(now_ns.to_bytes(8, "little"))
        h.update(bytes(ts.serialize_cdr(ros, typename)))
        n[0] += 1

    session.bus.tap(tap)
    session.bus.publish("/cmd_vel", Twist(Vector3(0.5, 0.1, 0.0), Vector3(0.0, 0.0, 0.3)))
    session.scheduler.run_for(1.0)
    session.close()
    return h.hexdigest(), n[0]


def test_same_seed_gives_identical_sensor_streams(room: Scenario) -> None:
    a, na = _stream_digest(room, 3)
    b, nb = _stream_digest(room, 3)
    c, _ = _stream_digest(room, 4)
    assert na == nb > 300
    assert a == b
    assert a != c


def test_lidar_beam_reads_the_known_wall_distance(room: Scenario, robot) -> None:
    session = make_session(room, options=SimOptions(camera=False, start_pose=SE2(5.0, 4.0, 0.0)))
    scans: list[LaserScan] = []
    session.bus.subscribe("/lidar_fl/scan", scans.append)  # type: ignore[arg-type]
    session.scheduler.run_for(2.0)
    session.close()
    spec = robot.lidars[0]
    assert spec.name == "lidar_fl" and spec.yaw_deg == 45.0
    # beam at -45 deg in the lidar frame points along map +x, to the east wall's inner face (x = 10)
    idx = round((-45.0 - spec.angle_min_deg) / 0.5)
    assert math.isclose(scans[0].angles()[idx], math.radians(-45.0), abs_tol=1e-9)
    expected = 10.0 - (5.0 + spec.xyz[0])
    r = np.array([s.ranges[idx] for s in scans], dtype=np.float64)
    r = r[np.isfinite(r)]
    sigma = room.noise.lidar.range_std_m
    assert len(r) >= 40
    assert np.all(np.abs(r - expected) < 5 * sigma)
    assert abs(r.mean() - expected) < 4 * sigma / math.sqrt(len(r))
    assert np.std(r) == pytest.approx(sigma, rel=0.35)
    assert all(s.header.frame_id == "lidar_fl" and s.ranges.dtype == np.float32 for s in scans)
    assert not any(np.isnan(s.ranges).any() for s in scans)


def _ellipse_centre_px(k: np.ndarray, c_opt: np.ndarray, radius: float) -> np.ndarray:
    """Image centre of a sphere's silhouette (an ellipse, not the projected centre)."""
    f = k[0, 0]
    d = float(np.linalg.norm(c_opt))
    theta = math.atan2(math.hypot(c_opt[0], c_opt[1]), c_opt[2])
    alpha = math.asin(radius / d)
    rho = f * math.sin(2 * theta) / (math.cos(2 * alpha) + math.cos(2 * theta))
    phi = math.atan2(c_opt[1], c_opt[0])
    return np.array([k[0, 2] + rho * math.cos(phi), k[1, 2] + rho * math.sin(phi)])


@pytest.mark.parametrize("point", [(5.0, 4.3, 0.5), (4.6, 3.6, 0.2), (6.0, 4.0, 0.35), (5.5, 4.9, 0.6)])
def test_known_point_projects_to_expected_pixel_with_camera_info(room: Scenario, robot, point) -> None:
    sc = _quiet(room)
    spec = build_spec(sc, robot)
    radius = 0.04
    glow = spec.add_material(name="glow", rgba=[1, 0, 0, 1], emission=1.0, specular=0.0, shininess=0.0)
    spec.worldbody.add_geom(
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[radius, 0, 0],
        pos=list(point),
        material=glow.name,
        contype=0,
        conaffinity=0,
    )
    world = compile_world(spec, sc, robot)
    pose = SE2(3.0, 4.0, math.radians(3.0))
    session = make_session(sc, options=SimOptions(camera=True, start_pose=pose), world=world)
    images: list[Image] = []
    infos: list = []
    session.bus.subscribe("/camera/image_raw", images.append)
    session.bus.subscribe("/camera/camera_info", infos.append)
    session.scheduler.run_for(0.01)
    optical = session.sim.camera_optical_in_map()
    session.close()
    img = images[0].data.astype(np.int32)
    mask = (img[:, :, 0] > 150) & (img[:, :, 1] < 80) & (img[:, :, 2] < 80)
    assert mask.sum() > 50
    rows, cols = np.nonzero(mask)
    centroid = np.array([cols.mean(), rows.mean()])
    k = infos[0].k.reshape(3, 3)
    # the description's optical frame placed at the true pose is MuJoCo's camera frame
    from amrdock.geometry.se3 import SE3

    base = SE3.from_xyz_rpy((pose.x, pose.y, 0.0), (0.0, 0.0, pose.yaw))
    described = base * robot.camera.optical_in_base
    assert np.allclose(described.rotation, optical.rotation, atol=1e-9)
    assert np.allclose(described.translation, optical.translation, atol=1e-9)
    c_opt = optical.inverse().apply(np.array(point))
    expected = _ellipse_centre_px(k, c_opt, radius)
    assert np.linalg.norm(centroid - expected) < 0.2, (centroid, expected)


def test_rendered_marker_is_detected_with_its_id(room: Scenario, robot) -> None:
    staging = room.staging_in_map()
    session = make_session(room, options=SimOptions(camera=True, start_pose=staging))
    images: list[Image] = []
    session.bus.subscribe("/camera/image_raw", images.append)
    session.scheduler.run_for(0.1)
    session.close()
    markers = room.dock_types[room.docks[0].type].markers
    marker = markers[0]  # the centre marker
    det = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, marker.dictionary)),
        cv2.aruco.DetectorParameters(),
    )
    gray = cv2.cvtColor(images[-1].data, cv2.COLOR_RGB2GRAY)
    corners, ids, _ = det.detectMarkers(gray)
    assert ids is not None and sorted(ids.reshape(-1).tolist()) == sorted(m.id for m in markers)
    # the centre marker is centred: staging is straight in front of the dock, camera at marker height
    k = ids.reshape(-1).tolist().index(marker.id)
    centre = corners[k].reshape(4, 2).mean(axis=0)
    assert abs(centre[0] - 319.5) < 3 and abs(centre[1] - 239.5) < 3


def test_driving_into_a_wall_counts_a_collision(room: Scenario) -> None:
    session = make_session(room, options=SimOptions(camera=False, start_pose=SE2(2.0, 2.0, math.pi)))
    for _ in range(40):
        session.bus.publish("/cmd_vel", Twist(Vector3(0.8, 0.0, 0.0), Vector3()))
        session.scheduler.run_for(0.1)
    session.close()
    assert session.sim.collisions >= 1
    assert session.sim.true_pose().x > 0.45  # the wall stopped it: contacts are real


def test_drive_respects_velocity_and_acceleration_limits(room: Scenario, robot) -> None:
    session = make_session(room, options=SimOptions(camera=False, start_pose=SE2(5.0, 4.0, 0.0)))
    v = []
    for _ in range(60):
        session.bus.publish("/cmd_vel", Twist(Vector3(5.0, 0.0, 0.0), Vector3(0.0, 0.0, 0.0)))
        session.scheduler.run_for(0.05)
        v.append(session.sim.true_twist()[0])
    session.close()
    lim = robot.limits
    v_arr = np.array(v)
    assert v_arr.max() <= lim.max_vel_x * 1.01
    assert v_arr[-1] > lim.max_vel_x * 0.95
    accel = np.diff(v_arr) / 0.05
    assert accel.max() <= lim.acc_lim_x * 1.05


def test_odometry_without_noise_follows_the_truth(room: Scenario) -> None:
    sc = _quiet(room)
    session = make_session(sc, options=SimOptions(camera=False, start="center"))
    for _ in range(20):
        session.bus.publish("/cmd_vel", Twist(Vector3(0.6, 0.2, 0.0), Vector3(0.0, 0.0, 0.4)))
        session.scheduler.run_for(0.1)
    start = sc.start_pose("center")
    truth_in_odom = start.inverse() * session.sim.true_pose()
    est = session.odom.pose
    session.close()
    # from the wheel encoders at 50 Hz: a few um of discretization while the twist changes
    assert abs(est.x - truth_in_odom.x) < 1e-5 and abs(est.y - truth_in_odom.y) < 1e-5


def test_marker_stays_fully_in_view_from_3_m_to_docked(room: Scenario) -> None:
    contact = room.contact_in_map()
    marker = room.dock_types[room.docks[0].type].markers[0]
    det = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, marker.dictionary)),
        cv2.aruco.DetectorParameters(),
    )
    for back_m in (0.0, 0.25, 0.5, 1.0, 2.0, 3.0):
        pose = contact * SE2(-back_m, 0.0, 0.0)  # backing away from the dock along its axis
        session = make_session(room, options=SimOptions(camera=True, start_pose=pose))
        images: list[Image] = []
        session.bus.subscribe("/camera/image_raw", images.append)
        session.scheduler.run_for(0.01)
        session.close()
        corners, ids, _ = det.detectMarkers(cv2.cvtColor(images[0].data, cv2.COLOR_RGB2GRAY))
        assert ids is not None and marker.id in ids.reshape(-1), f"not detected {back_m} m behind contact"
        c = corners[ids.reshape(-1).tolist().index(marker.id)].reshape(4, 2)
        assert (c[:, 0] > 5).all() and (c[:, 0] < 634).all() and (c[:, 1] > 5).all() and (c[:, 1] < 474).all()


def test_ground_truth_is_not_for_the_stack(room: Scenario) -> None:
    from amrdock.errors import AmrdockError

    session = make_session(room, options=SimOptions(camera=False))
    with pytest.raises(AmrdockError, match="ground truth is for benchmarks only"):
        session.bus.subscribe("/ground_truth/odom", print)
    session.bus.subscribe("/ground_truth/odom", print, privileged=True)
    session.close()


def test_imu_has_a_bias_and_noise_when_still(room: Scenario) -> None:
    session = make_session(room, options=SimOptions(camera=False, start="center"))
    rates: list[float] = []
    session.bus.subscribe("/imu/data", lambda m: rates.append(m.angular_velocity.z))  # type: ignore[attr-defined]
    session.scheduler.run_for(3.0)
    session.close()
    r = np.array(rates)
    nz = room.noise.imu
    assert len(r) >= 300
    assert np.std(r) == pytest.approx(nz.gyro_std_rps, rel=0.2)
    assert abs(r.mean()) > 3 * nz.gyro_std_rps / math.sqrt(len(r))  # a bias, not zero mean
    assert abs(r.mean()) < 5 * nz.gyro_bias_std_rps


def test_camera_blur_option_smooths_the_image(room: Scenario) -> None:
    sc = _quiet(room)
    blurred = dataclasses.replace(
        sc,
        noise=dataclasses.replace(sc.noise, camera=dataclasses.replace(sc.noise.camera, blur_sigma_px=2.0)),
    )
    grads = []
    for scen in (sc, blurred):
        session = make_session(scen, options=SimOptions(camera=True, start_pose=room.staging_in_map()))
        images: list[Image] = []
        session.bus.subscribe("/camera/image_raw", images.append)
        session.scheduler.run_for(0.01)
        session.close()
        g = images[0].data.astype(np.float64).mean(axis=2)
        grads.append((np.diff(g, axis=1) ** 2).mean())  # edge energy (total variation survives blur)
    assert grads[1] < 0.5 * grads[0]


def test_imu_measures_the_centripetal_acceleration_of_a_circle(room: Scenario) -> None:
    session = make_session(_quiet(room), options=SimOptions(camera=False, start="center"))
    acc: list[tuple[float, float, float]] = []
    session.bus.subscribe(
        "/imu/data",
        lambda m: acc.append((m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z)),  # type: ignore[attr-defined]
    )
    for _ in range(60):  # 0.5 m/s on a 1 m radius circle
        session.bus.publish("/cmd_vel", Twist(Vector3(0.5, 0.0, 0.0), Vector3(0.0, 0.0, 0.5)))
        session.scheduler.run_for(0.1)
    session.close()
    a = np.array(acc[-200:])  # the last 2 s, at constant speed
    noise = room.noise.imu.accel_std_mps2
    assert abs(a[:, 0].mean()) < 3 * noise
    assert a[:, 1].mean() == pytest.approx(0.5 * 0.5, abs=3 * noise)  # v * w toward the centre (+y)
    assert a[:, 2].mean() == pytest.approx(9.81, abs=3 * noise)
