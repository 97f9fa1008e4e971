"""Builders and readers for every message of the graph.

The nodes and the in-process engine build their messages here, so both publish byte-identical CDR.
Message classes only: no rclpy import (the engine serializes with rclpy itself).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped, TwistStamped, Vector3Stamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from gimbal_plant.ros import topics

NS_PER_S = 1_000_000_000


def stamp(t_ns: int) -> Time:
    return Time(sec=t_ns // NS_PER_S, nanosec=t_ns % NS_PER_S)


def stamp_ns(msg_stamp: Time) -> int:
    return msg_stamp.sec * NS_PER_S + msg_stamp.nanosec


def clock(t_ns: int) -> Clock:
    return Clock(clock=stamp(t_ns))


def _vector3(t_ns: int, frame: str, x: float, y: float, z: float) -> Vector3Stamped:
    msg = Vector3Stamped()
    msg.header.stamp = stamp(t_ns)
    msg.header.frame_id = frame
    msg.vector.x, msg.vector.y, msg.vector.z = float(x), float(y), float(z)
    return msg


def base_twist(t_ns: int, omega: Sequence[float]) -> TwistStamped:
    msg = TwistStamped()
    msg.header.stamp = stamp(t_ns)
    msg.header.frame_id = topics.FRAME_BASE
    a = msg.twist.angular
    a.x, a.y, a.z = (float(v) for v in omega)
    return msg


def base_accel(t_ns: int, omega_dot: Sequence[float], linear: Sequence[float]) -> AccelStamped:
    msg = AccelStamped()
    msg.header.stamp = stamp(t_ns)
    msg.header.frame_id = topics.FRAME_BASE
    a, li = msg.accel.angular, msg.accel.linear
    a.x, a.y, a.z = (float(v) for v in omega_dot)
    li.x, li.y, li.z = (float(v) for v in linear)
    return msg


def los_command(t_ns: int, elevation: float, azimuth: float) -> Vector3Stamped:
    """A LOS rate (rad/s) or angle (rad) command: y elevation, z azimuth (frame gimbal_inner)."""
    return _vector3(t_ns, topics.FRAME_INNER, 0.0, elevation, azimuth)


def los_rate(t_ns: int, omega_a: Sequence[float]) -> Vector3Stamped:
    return _vector3(t_ns, topics.FRAME_INNER, *omega_a)


def los_angle(t_ns: int, elevation: float, azimuth: float) -> Vector3Stamped:
    return _vector3(t_ns, topics.FRAME_INNER, 0.0, elevation, azimuth)


def joint_states(
    t_ns: int, position: Sequence[float], velocity: Sequence[float], effort: Sequence[float]
) -> JointState:
    msg = JointState()
    msg.header.stamp = stamp(t_ns)
    msg.name = list(topics.JOINTS)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    msg.effort = [float(v) for v in effort]
    return msg


def motor_voltage(t_ns: int, joints: Sequence[str], volts: Sequence[float]) -> JointState:
    """Armature voltage per joint in ``effort`` (V); ``joints`` are the axes this controller serves."""
    msg = JointState()
    msg.header.stamp = stamp(t_ns)
    msg.name = list(joints)
    msg.effort = [float(v) for v in volts]
    return msg


def disturbance(
    t_ns: int, dynamic_az: float, dynamic_el: float, static_az: float, static_el: float
) -> JointState:
    msg = JointState()
    msg.header.stamp = stamp(t_ns)
    msg.name = list(topics.DISTURBANCE_NAMES)
    msg.effort = [float(dynamic_az), float(dynamic_el), float(static_az), float(static_el)]
    return msg


def gyro(t_ns: int, rate_rde: Sequence[float], noise_density: float = 0.0) -> Imu:
    """Measured inertial rates of the inner gimbal; no orientation, no linear acceleration."""
    msg = Imu()
    msg.header.stamp = stamp(t_ns)
    msg.header.frame_id = topics.FRAME_INNER
    msg.orientation_covariance[0] = -1.0  # REP-145: orientation not provided
    msg.linear_acceleration_covariance[0] = -1.0
    w = msg.angular_velocity
    w.x, w.y, w.z = (float(v) for v in rate_rde)
    var = float(noise_density) ** 2
    msg.angular_velocity_covariance[0] = var
    msg.angular_velocity_covariance[4] = var
    msg.angular_velocity_covariance[8] = var
    return msg


LEVELS = {
    "OK": DiagnosticStatus.OK,
    "WARN": DiagnosticStatus.WARN,
    "ERROR": DiagnosticStatus.ERROR,
    "STALE": DiagnosticStatus.STALE,
}


def diagnostics(
    t_ns: int, node_name: str, level: str, message: str, values: dict[str, object]
) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = stamp(t_ns)
    status = DiagnosticStatus(
        level=LEVELS[level],
        name=f"gimbal_sim: {node_name}",
        message=message,
        hardware_id="gimbal_sim",
        values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()],
    )
    msg.status = [status]
    return msg


def finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)
