<?xml version="1.0"?>
<robot name="amr-v1">
  <link name="base_footprint" />
  <link name="base_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <box size="1 0.8 0.34" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <box size="1 0.8 0.34" />
      </geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="250" />
      <inertia ixx="15.7417" iyy="23.2417" izz="34.1667" ixy="0" ixz="0" iyz="0" />
    </inertial>
  </link>
  <joint name="base_link_joint" type="fixed">
    <parent link="base_footprint" />
    <child link="base_link" />
    <origin xyz="0 0 0.23" rpy="0 0 0" />
  </joint>
  <link name="lidar_fl" />
  <joint name="lidar_fl_joint" type="fixed">
    <parent link="base_footprint" />
    <child link="lidar_fl" />
    <origin xyz="0.46 0.36 0.2" rpy="0 0 0.7853981634" />
  </joint>
  <link name="lidar_fr" />
  <joint name="lidar_fr_joint" type="fixed">
    <parent link="base_footprint" />
    <child link="lidar_fr" />
    <origin xyz="0.46 -0.36 0.2" rpy="0 0 -0.7853981634" />
  </joint>
  <link name="lidar_rear" />
  <joint name="lidar_rear_joint" type="fixed">
    <parent link="base_footprint" />
    <child link="lidar_rear" />
    <origin xyz="-0.46 0 0.2" rpy="0 0 3.141592654" />
  </joint>
  <link name="camera_link" />
  <joint name="camera_link_joint" type="fixed">
    <parent link="base_footprint" />
    <child link="camera_link" />
    <origin xyz="0.5 0 0.35" rpy="0 0 0" />
  </joint>
  <link name="camera_optical" />
  <joint name="camera_optical_joint" type="fixed">
    <parent link="camera_link" />
    <child link="camera_optical" />
    <origin xyz="0 0 0" rpy="-1.570796327 0 -1.570796327" />
  </joint>
  <link name="imu_link" />
  <joint name="imu_link_joint" type="fixed">
    <parent link="base_footprint" />
    <child link="imu_link" />
    <origin xyz="0 0 0.2" rpy="0 0 0" />
  </joint>
  <!-- lidar_fl: 541 beams -135..135 deg, 0.05..30 m, 25 Hz -->
  <!-- lidar_fr: 541 beams -135..135 deg, 0.05..30 m, 25 Hz -->
  <!-- lidar_rear: 541 beams -135..135 deg, 0.05..30 m, 25 Hz -->
  <!-- camera: 640x480, vertical fov 60 deg (hfov 75.2), 15 Hz -->
</robot>
