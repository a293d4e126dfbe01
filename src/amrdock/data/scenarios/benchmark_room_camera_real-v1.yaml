# benchmark_room_camera_real-v1: benchmark_room-v1 (same room, dock, starts and noise) seen
# through a camera as real robots have it (issue 10, condition camera_real of
# `amrdock bench docking`): a wide-angle lens's distortion (k1 = -0.3), a calibration that is
# slightly wrong as a good checkerboard calibration is (focal length +0.3 %, principal point
# 1.5 px off, distortion coefficients 10 % too strong; /camera/camera_info publishes it, the
# renderer uses the truth) and the real image formation (amrdock.sim.image_formation.REAL_FORMATION,
# matched to OpenCV's ChArUco photos by `amrdock bench corners`, see benchmarks/notes/camera.md):
# blur in linear light, shot and read noise, sRGB-like transfer curve, JPEG 90, a rolling shutter. Poses are [x_m, y_m, yaw_deg]
# in map (= simulator world) coordinates; the origin is the room's SW corner.
id: benchmark_room_camera_real-v1
version: 1
description: benchmark_room-v1 through a wide-angle, slightly miscalibrated camera with real image formation.
seed: 0
robot: amr-v1
world:
  size: [10.0, 8.0]
  wall_height_m: 2.5
  boxes:
    - {name: box_ne, center: [8.6, 6.8], size: [1.2, 0.8, 1.0], kind: clutter}
    - {name: box_se, center: [8.0, 1.0], size: [0.8, 0.8, 1.2], yaw_deg: 30.0, kind: clutter}
    - {name: pillar_c, center: [6.0, 5.5], size: [0.4, 0.4, 2.5], kind: building}
    - {name: shelf_n, center: [3.5, 7.6], size: [3.0, 0.6, 1.8], kind: rack}
    - {name: pallet_s, center: [4.0, 0.6], size: [1.2, 0.8, 0.9], kind: pallet}
dock_types:
  aruco_vee3_v1:
    # amrdock's default dock: a 0.18 m DICT_5X5_250 marker (id 7) flat on the backboard between
    # two 0.18 m wings (ids 8, 9) turned 45 deg toward the approach axis (a concave "V"). The
    # angled wings make yaw observable head-on and the rig has no planar flip; chosen by
    # measurement (amrdock.eval.bench_markers, see the perception report). Wing centres at
    # y = +-0.32 m; each wing's inner edge touches the backboard face.
    markers:
      - {id: 7, dictionary: DICT_5X5_250, size_m: 0.18, quiet_zone_m: 0.03, xyz: [0.002, 0.0, 0.35], rpy_deg: [90.0, 0.0, 90.0]}
      - {id: 8, dictionary: DICT_5X5_250, size_m: 0.18, quiet_zone_m: 0.03, xyz: [0.102, 0.32, 0.35], rpy_deg: [90.0, 0.0, 45.0]}
      - {id: 9, dictionary: DICT_5X5_250, size_m: 0.18, quiet_zone_m: 0.03, xyz: [0.102, -0.32, 0.35], rpy_deg: [90.0, 0.0, 135.0]}
    contact_in_dock: [0.90, 0.0, 180.0]
    staging_offset_m: 1.0
    width_m: 0.9
    backboard_height_m: 0.7
    lip_length_m: 0.45
    lip_height_m: 0.03
docks:
  - {id: dock_1, type: aruco_vee3_v1, pose: [0.3, 4.0, 0.0]}
starts:
  staging: [2.2, 4.0, 180.0]
  center: [5.0, 4.0, 180.0]
  room_east: [8.0, 4.0, 90.0]
routes:
  loop: [[5.0, 4.0], [7.3, 2.6], [7.4, 4.4], [6.8, 6.6], [4.0, 6.4], [2.5, 4.0], [4.0, 2.0], [5.0, 4.0]]
noise:
  lidar: {range_std_m: 0.01, dropout_prob: 0.002, sweep_chunks: 2}
  camera:
    shadows: false
    # image formation (REAL_FORMATION)
    pixel_std: 2.0
    shot_noise: 0.5
    blur_sigma_px: 0.8
    exposure: 1.0
    gamma: 2.2
    jpeg_quality: 90
    rolling_shutter_line_s: 3.0e-5
    rolling_shutter_depth_m: 1.5
    # the true lens: plumb_bob k1, k2, p1, p2, k3
    distortion: [-0.3, 0.09, 0.0005, -0.0003, 0.0]
    # what the calibration publishes
    calibration_focal_error: 0.003
    calibration_principal_error_px: [1.2, -0.9]
    calibration_distortion_residual: 0.10
  odom: {alpha1: 0.02, alpha2: 0.01, alpha3: 0.02, alpha4: 0.01, alpha5: 0.01}
  imu: {gyro_std_rps: 0.002, gyro_bias_std_rps: 0.002, gyro_bias_walk_rps: 1.0e-5, accel_std_mps2: 0.02}
