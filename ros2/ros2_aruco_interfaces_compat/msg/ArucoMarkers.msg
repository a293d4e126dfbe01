# Re-declaration of ros2_aruco_interfaces/msg/ArucoMarkers (JMU-ROBOTICS-VIVA/ros2_aruco), same
# package name, so the DDS type name and RIHS01 hash equal upstream's.
std_msgs/Header header
int64[] marker_ids
geometry_msgs/Pose[] poses
