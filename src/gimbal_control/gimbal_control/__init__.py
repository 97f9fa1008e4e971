"""gimbal_control: model core (no rclpy) and thin ROS 2 node adapters."""
