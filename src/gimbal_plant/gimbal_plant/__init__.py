"""gimbal_plant: model core (no rclpy) and thin ROS 2 node adapters."""
