# Detected fiducial markers, one pose per id, in header.frame_id (the camera optical frame).
# Field for field the same as ros2_aruco_interfaces/msg/ArucoMarkers (JMU-ROBOTICS-VIVA/ros2_aruco).
std_msgs/Header header
int64[] marker_ids
geometry_msgs/Pose[] poses
