"""The graph's message classes (for publishers and subscriptions) and the /diagnostics encoder.

The loop messages themselves are published and read as CDR bytes (``gimbal_common.ros.wire``), by
the nodes and by the in-process engine alike. Message classes only: no rclpy import.
"""

from __future__ import annotations

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import AccelStamped, TwistStamped, Vector3Stamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from gimbal_common.ros import wire
from gimbal_common.timebase import NS_PER_S

__all__ = ["AccelStamped", "Clock", "DiagnosticArray", "Imu", "JointState", "TwistStamped", "Vector3Stamped"]


def stamp(t_ns: int) -> Time:
    return Time(sec=t_ns // NS_PER_S, nanosec=t_ns % NS_PER_S)


LEVELS = {
    "OK": DiagnosticStatus.OK,
    "WARN": DiagnosticStatus.WARN,
    "ERROR": DiagnosticStatus.ERROR,
    "STALE": DiagnosticStatus.STALE,
}
HARDWARE_ID = "gimbal_sim"


def diagnostics(t_ns: int, node_name: str, level: str, message: str, values: dict[str, object]) -> bytes:
    """/diagnostics of a node: one DiagnosticStatus (``gimbal_sim: <node>``, ``values`` as key-value
    strings), stamped ``t_ns``, as the CDR that rclpy serializes the message object into, with
    zeroed padding (rclpy's holds whatever memory held; tests/test_diagnostics_wire.py): building
    the object and serializing it cost several times more, on the real-time graph's one thread."""
    name = f"{HARDWARE_ID}: {node_name}"
    return wire.diagnostic_array(t_ns, LEVELS[level], name, message, HARDWARE_ID, values)
