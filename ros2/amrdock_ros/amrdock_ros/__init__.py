"""ROS 2 adapters over the amrdock stack (rclpy lives here, never in ``amrdock``)."""
