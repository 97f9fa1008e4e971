"""The gimbal graph's topics and types (DESIGN.md, docs/architecture.md "Messages on the wire")."""

from __future__ import annotations

TOPICS: dict[str, str] = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/base/twist": "geometry_msgs/msg/TwistStamped",
    "/base/accel": "geometry_msgs/msg/AccelStamped",
    "/gimbal/cmd/los_rate": "geometry_msgs/msg/Vector3Stamped",
    "/gimbal/cmd/los_angle": "geometry_msgs/msg/Vector3Stamped",
    "/gimbal/joint_states": "sensor_msgs/msg/JointState",
    "/gimbal/los_rate": "geometry_msgs/msg/Vector3Stamped",
    "/gimbal/los_angle": "geometry_msgs/msg/Vector3Stamped",
    "/gimbal/gyro": "sensor_msgs/msg/Imu",
    "/gimbal/motor/voltage": "sensor_msgs/msg/JointState",
    "/gimbal/motor/current": "sensor_msgs/msg/JointState",
    "/gimbal/disturbance": "sensor_msgs/msg/JointState",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}

# The topic whose stamps define the steps of a run (one message per step, from the plant).
STEP_TOPIC = "/gimbal/joint_states"
JOINTS = ("azimuth", "elevation")
DISTURBANCE_NAMES = ("azimuth/dynamic", "elevation/dynamic", "azimuth/static", "elevation/static")
