# benchmark_room_single-v1: benchmark_room-v1 with the thesis's own dock: one 0.15 m
# DICT_5X5_250 marker (id 7) at 0.35 m. The same small measurement room (about
# 10 x 8 m) with one ArUco dock on the west side. Poses are [x_m, y_m, yaw_deg]
# in map (= simulator world) coordinates; the origin is the room's SW corner.
id: benchmark_room_single-v1
version: 1
description: Small measurement room with the thesis's single-marker ArUco dock.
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
  aruco_single_v1:
    markers:
      - {id: 7, dictionary: DICT_5X5_250, size_m: 0.15, quiet_zone_m: 0.03, xyz: [0.002, 0.0, 0.35], rpy_deg: [90.0, 0.0, 90.0]}
    contact_in_dock: [0.90, 0.0, 180.0]
    staging_offset_m: 1.0
    width_m: 0.9
    backboard_height_m: 0.7
    lip_length_m: 0.65  # the front wheels cross its edge 10 cm before the contact
    lip_height_m: 0.03
docks:
  - {id: dock_1, type: aruco_single_v1, pose: [0.3, 4.0, 0.0]}
starts:
  staging: [2.2, 4.0, 180.0]
  center: [5.0, 4.0, 180.0]
  room_east: [8.0, 4.0, 90.0]
routes:
  loop: [[5.0, 4.0], [7.3, 2.6], [7.4, 4.4], [6.8, 6.6], [4.0, 6.4], [2.5, 4.0], [4.0, 2.0], [5.0, 4.0]]
noise:
  lidar: {range_std_m: 0.01, dropout_prob: 0.002, sweep_chunks: 2}
  camera: {pixel_std: 2.0, blur_sigma_px: 0.0, shadows: false}
  odom: {alpha1: 0.02, alpha2: 0.01, alpha3: 0.02, alpha4: 0.01, alpha5: 0.01}
  imu: {gyro_std_rps: 0.002, gyro_bias_std_rps: 0.002, gyro_bias_walk_rps: 1.0e-5, accel_std_mps2: 0.02}
  # the drive as real ones are (issue 10): 30 ms latency, wheel deadband 3 mm/s and 0.5 mm/s
  # steps, per-wheel gain error of std 1 % (about 2 % at 2 sigma), up to 30 % traction lost on the dock lip's edge
  base: {latency_s: 0.03, wheel_deadband_mps: 0.003, wheel_quantum_mps: 0.0005, wheel_gain_std: 0.01, lip_slip_max: 0.3, lip_zone_m: 0.06}
