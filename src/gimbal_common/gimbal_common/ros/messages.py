"""The graph's message classes (for publishers and subscriptions) and the /diagnostics encoder.

The loop messages themselves are published and read as CDR bytes (``gimbal_common.ros.wire``), by
the nodes and by the in-process engine alike. Message classes only: no rclpy import.
"""

from __future__ import annotations

import struct

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import AccelStamped, TwistStamped, Vector3Stamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from gimbal_common.ros.wire import _ENCAPSULATION_LE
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

# A DiagnosticArray of one DiagnosticStatus as CDR (``wire``'s layout): encapsulation, stamp,
# frame_id "" (uint32 1, NUL), padding to 4, the status sequence's count (1), the status's level.
_HEAD = struct.Struct("<4siII4xIc")
_U32 = struct.Struct("<I").pack
_PAD = (b"", b"\x00", b"\x00\x00", b"\x00\x00\x00")


def diagnostics(t_ns: int, node_name: str, level: str, message: str, values: dict[str, object]) -> bytes:
    """/diagnostics of a node: one DiagnosticStatus (``gimbal_sim: <node>``, ``values`` as key-value
    strings), stamped ``t_ns``, as the CDR that rclpy serializes the message object into, with
    zeroed padding (rclpy's holds whatever memory held; tests/test_diagnostics_wire.py): building
    the object and serializing it cost several times more, on the real-time graph's one thread."""
    sec, nsec = divmod(t_ns, NS_PER_S)
    parts = [_HEAD.pack(_ENCAPSULATION_LE, sec, nsec, 1, 1, LEVELS[level])]
    pos = _HEAD.size
    strings = [f"{HARDWARE_ID}: {node_name}", message, HARDWARE_ID]
    for key, value in values.items():
        strings += (str(key), str(value))
    for i, text in enumerate(strings):
        if i == 3:  # the values' count, after the status's three strings
            pad = -pos % 4
            parts.append(_PAD[pad] + _U32(len(values)))
            pos += pad + 4
        data = text.encode()
        pad = -pos % 4  # aligned from the body's start, 4 bytes in (the same modulo 4)
        parts.append(_PAD[pad] + _U32(len(data) + 1) + data + b"\x00")  # a string's count has its NUL
        pos += pad + 5 + len(data)
    if len(strings) == 3:  # no values: the count closes the message
        parts.append(_PAD[-pos % 4] + _U32(0))
    return b"".join(parts)
