"""Topic names of the graph (a contract: README.md "Topics") and the frames their data is expressed in."""

CLOCK = "/clock"
BASE_TWIST = "/base/twist"
BASE_ACCEL = "/base/accel"
CMD_LOS_RATE = "/gimbal/cmd/los_rate"
CMD_LOS_ANGLE = "/gimbal/cmd/los_angle"
JOINT_STATES = "/gimbal/joint_states"
LOS_RATE = "/gimbal/los_rate"
LOS_ANGLE = "/gimbal/los_angle"
GYRO = "/gimbal/gyro"
MOTOR_VOLTAGE = "/gimbal/motor/voltage"
MOTOR_CURRENT = "/gimbal/motor/current"
DISTURBANCE = "/gimbal/disturbance"
DIAGNOSTICS = "/diagnostics"

# Frames: the paper's frames, named (REP-103 allows named FRD frames; the paper's k axis points down).
FRAME_BASE = "base"  # P (i, j, k)
FRAME_OUTER = "gimbal_outer"  # B (n, e, k)
FRAME_INNER = "gimbal_inner"  # A (r, e, d); r is the sensor's line of sight

JOINTS = ("azimuth", "elevation")
DISTURBANCE_NAMES = ("azimuth/dynamic", "elevation/dynamic", "azimuth/static", "elevation/static")

# Message types per topic, as rosbag2 names them.
TYPES = {
    CLOCK: "rosgraph_msgs/msg/Clock",
    BASE_TWIST: "geometry_msgs/msg/TwistStamped",
    BASE_ACCEL: "geometry_msgs/msg/AccelStamped",
    CMD_LOS_RATE: "geometry_msgs/msg/Vector3Stamped",
    CMD_LOS_ANGLE: "geometry_msgs/msg/Vector3Stamped",
    JOINT_STATES: "sensor_msgs/msg/JointState",
    LOS_RATE: "geometry_msgs/msg/Vector3Stamped",
    LOS_ANGLE: "geometry_msgs/msg/Vector3Stamped",
    GYRO: "sensor_msgs/msg/Imu",
    MOTOR_VOLTAGE: "sensor_msgs/msg/JointState",
    MOTOR_CURRENT: "sensor_msgs/msg/JointState",
    DISTURBANCE: "sensor_msgs/msg/JointState",
    DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
}
