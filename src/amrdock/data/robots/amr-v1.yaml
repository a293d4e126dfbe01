# amr-v1: the thesis's omnidirectional forklift base, about 1.0 x 0.8 m.
# Frames are in base_footprint (x forward, y left, z up). Three 270-degree
# safety lidars: two at the front corners looking diagonally out, one at the
# rear centre looking back, as in the thesis's ros2_laser_scan_merger setup.
name: amr-v1
length_m: 1.0
width_m: 0.8
height_m: 0.40
ground_clearance_m: 0.06
mass_kg: 250.0
lidars:
  - {name: lidar_fl, xyz: [0.46, 0.36, 0.20], yaw_deg: 45.0, angle_min_deg: -135.0, angle_max_deg: 135.0, beams: 541}
  - {name: lidar_fr, xyz: [0.46, -0.36, 0.20], yaw_deg: -45.0, angle_min_deg: -135.0, angle_max_deg: 135.0, beams: 541}
  - {name: lidar_rear, xyz: [-0.46, 0.0, 0.20], yaw_deg: 180.0, angle_min_deg: -135.0, angle_max_deg: 135.0, beams: 541}
camera:
  name: camera
  xyz: [0.50, 0.0, 0.35]
  rpy_deg: [0.0, 0.0, 0.0]
  width: 640
  height: 480
  fovy_deg: 60.0
  rate_hz: 15.0
imu:
  xyz: [0.0, 0.0, 0.20]
  rate_hz: 100.0
limits:
  max_vel_x: 1.2
  max_vel_y: 0.5
  max_vel_theta: 1.0
  acc_lim_x: 0.5
  acc_lim_y: 0.5
  acc_lim_theta: 0.8
  actuator_lag_s: 0.05
odom_rate_hz: 50.0
# four mecanum wheels at (+-x_m, +-y_m); the simulated drive maps twists to their rim speeds
wheels: {x_m: 0.35, y_m: 0.30, radius_m: 0.1}
# charging contact plates on the front face, where the dock's spring contacts land
charging_pads: {y_m: 0.30, z_m: 0.11, width_m: 0.02, height_m: 0.04}
