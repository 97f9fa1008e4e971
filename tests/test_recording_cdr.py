"""The exact CDR serializer gives the wire length (mcap_ros2's encoder) and round-trips."""

from __future__ import annotations

from geometry_msgs.msg import Vector3Stamped
from mcap_ros2._dynamic import serialize_dynamic
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from gimbal_ws.recording import cdr, msgdefs
from gimbal_ws.recording.synthetic import _joints, _vec

TYPE = "sensor_msgs/msg/JointState"


def test_exact_size_matches_reference_encoder():
    enc = serialize_dynamic(TYPE, msgdefs.full_definition(TYPE))[TYPE]
    cases = [
        _joints(5, ["azimuth"], effort=[1.5]),
        _joints(7, ["azimuth", "elevation"], [0.1, 0.2], [0.3, 0.4], [0.5, 0.6]),
        _joints(9, ["azimuth/dynamic", "elevation/dynamic", "azimuth/static"], effort=[1.0, 2.0, 3.0]),
        JointState(),
    ]
    for msg in cases:
        out = cdr.serialize(msg, TYPE)
        ref = enc(msg)
        assert len(out) == len(ref)
        assert deserialize_message(out, JointState) == msg
    v = _vec(123, "gimbal_inner", 1.0, 2.0, 3.0)
    vt = "geometry_msgs/msg/Vector3Stamped"
    out = cdr.serialize(v, vt)
    # Same length and content; only alignment padding may differ (rmw leaves it uninitialized).
    assert len(out) == len(serialize_dynamic(vt, msgdefs.full_definition(vt))[vt](v))
    assert deserialize_message(out, Vector3Stamped) == v
