"""Topic names of the graph (a contract: README.md "Topics") and the frames their data is expressed
in. Which node publishes and reads each, with its type, is the port table (``gimbal_common.ros.ports``)."""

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
LOCKSTEP_READY = "/gimbal/lockstep/ready"  # the lockstep start handshake (std_msgs/String, not recorded)
# Derived by every recording and the Foxglove bridge from /gimbal/joint_states (no node publishes them).
TF = "/tf"
TF_STATIC = "/tf_static"
ROBOT_DESCRIPTION = "/robot_description"

# Frames: the paper's frames, named (REP-103 allows named FRD frames; the paper's k axis points down).
FRAME_BASE = "base"  # P (i, j, k)
FRAME_OUTER = "gimbal_outer"  # B (n, e, k)
FRAME_INNER = "gimbal_inner"  # A (r, e, d); r is the sensor's line of sight

# The gimbal's joints, in this order wherever a message or a trace lists them (JointState names,
# voltages, the loader's columns).
JOINTS = ("azimuth", "elevation")
# the motor side of each joint, in /gimbal/joint_states after JOINTS when a structural mode is on
# (gimbal_plant.kernels.structure): the rotors' angles and rates, effort = the shaft's torque
MOTOR_JOINTS = ("azimuth_motor", "elevation_motor")
DISTURBANCE_NAMES = ("azimuth/dynamic", "elevation/dynamic", "azimuth/static", "elevation/static")
