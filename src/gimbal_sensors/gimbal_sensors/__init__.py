"""gimbal_sensors: model core (no rclpy) and thin ROS 2 node adapters."""
