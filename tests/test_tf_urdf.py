"""The gimbal's URDF and the /tf, /tf_static, /robot_description a recording derives from its joint
states: well-formed, decodable by mcap-ros2 and rosbags from the stored definitions, and equal to the
rotations of eqs (4), (5)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from gimbal_common.ros import wire
from gimbal_plant.params import PlantParams
from gimbal_plant.urdf import gimbal_urdf

from gimbal_ws.recording import tf
from gimbal_ws.recording.writer import RunWriter


def _rot(q) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_urdf_joints_and_limits_come_from_the_parameters() -> None:
    params = PlantParams()
    robot = ET.fromstring(gimbal_urdf(params))
    joints = {j.get("name"): j for j in robot.iter("joint")}
    assert joints["azimuth"].get("type") == "continuous"
    assert joints["azimuth"].find("axis").get("xyz") == "0 0 1"
    assert joints["elevation"].find("axis").get("xyz") == "0 1 0"
    m = params.motor_elevation
    limit = joints["elevation"].find("limit")
    assert float(limit.get("effort")) == pytest_approx(m.torque_constant * m.voltage_limit / m.resistance)
    assert float(limit.get("velocity")) == pytest_approx(m.voltage_limit / m.back_emf_constant)
    travel = params.limits_elevation.travel  # the plant's hard stops
    assert joints["elevation"].get("type") == "revolute"
    assert (float(limit.get("lower")), float(limit.get("upper"))) == (-travel, travel)
    stops = PlantParams.from_flat({"limits.azimuth.travel": 3.0, "limits.elevation.travel": 0.0})
    joints = {j.get("name"): j for j in ET.fromstring(gimbal_urdf(stops)).iter("joint")}
    assert joints["azimuth"].get("type") == "revolute" and joints["elevation"].get("type") == "continuous"
    assert float(joints["azimuth"].find("limit").get("upper")) == 3.0
    inner = next(link for link in robot.iter("link") if link.get("name") == "gimbal_inner")
    iyy = float(inner.find("inertial/inertia").get("iyy"))
    assert iyy == pytest_approx(params.body_inertias()[0][1, 1])


def pytest_approx(v: float):
    import pytest

    return pytest.approx(v, rel=1e-5)


def test_tf_rotations_are_the_papers_frame_changes() -> None:
    """A vector in B expressed in P is R(q_outer) v: eq (4) is the transpose (P -> B)."""
    eta, eps = 0.7, -0.3
    from gimbal_plant.urdf import joint_rotations

    q_outer, q_inner = joint_rotations(eta, eps)
    w_p = np.array([0.3, -0.2, 0.5])
    w_b = _rot(q_outer).T @ w_p
    assert w_b[0] == pytest_approx(math.cos(eta) * w_p[0] + math.sin(eta) * w_p[1])  # eq (4a)
    assert w_b[1] == pytest_approx(-math.sin(eta) * w_p[0] + math.cos(eta) * w_p[1])  # eq (4b)
    w_a = _rot(q_inner).T @ w_b
    assert w_a[0] == pytest_approx(math.cos(eps) * w_b[0] - math.sin(eps) * w_b[2])  # eq (5a)
    assert w_a[2] == pytest_approx(math.sin(eps) * w_b[0] + math.cos(eps) * w_b[2])  # eq (5c)


def test_recording_derives_tf_readable_by_mcap_and_rosbags(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    angles = [(0.01 * k, -0.02 * k) for k in range(5)]
    with RunWriter(bag, derive_tf=True) as w:
        w.add_topic("/gimbal/joint_states", "sensor_msgs/msg/JointState")
        for k, (eta, eps) in enumerate(angles):
            w.write(
                "/gimbal/joint_states",
                wire.joint_states(k * 1_000_000, (eta, eps), (0, 0), (0, 0)),
                k * 1_000_000,
            )
        counts = w.counts()
    assert counts["/tf"] == 5 and counts["/tf_static"] == 1 and counts["/robot_description"] == 1

    from mcap_ros2.reader import read_ros2_messages

    seen = []
    for m in read_ros2_messages(str(bag / "run_0.mcap"), topics=["/tf", "/robot_description"]):
        if m.channel.topic == "/robot_description":
            ET.fromstring(m.ros_msg.data)
            continue
        outer, inner = m.ros_msg.transforms
        assert (outer.header.frame_id, outer.child_frame_id) == ("base", "gimbal_outer")
        assert (inner.header.frame_id, inner.child_frame_id) == ("gimbal_outer", "gimbal_inner")
        eta = 2 * math.atan2(outer.transform.rotation.z, outer.transform.rotation.w)
        eps = 2 * math.atan2(inner.transform.rotation.y, inner.transform.rotation.w)
        seen.append((m.log_time_ns, eta, eps))
    assert [(t, pytest_approx(a), pytest_approx(b)) for t, a, b in seen] == [
        (k * 1_000_000, a, b) for k, (a, b) in enumerate(angles)
    ]

    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    if "tf2_msgs/msg/TFMessage" not in store.fielddefs:
        store.register(get_types_from_msg(tf.TF_DEFINITION, "tf2_msgs/msg/TFMessage"))
    with AnyReader([bag], default_typestore=store) as reader:
        conns = [c for c in reader.connections if c.topic in ("/tf", "/tf_static")]
        msgs = [reader.deserialize(raw, c.msgtype) for c, _t, raw in reader.messages(connections=conns)]
    static = [m for m in msgs if m.transforms[0].child_frame_id == "base"]
    assert len(static) == 1 and static[0].transforms[0].transform.rotation.x == 1.0
    assert len(msgs) == 6


def test_joint_rotations_rows_are_joint_rotations_bit_for_bit() -> None:
    """The bulk /tf's quaternions are the doubles ``joint_rotations`` gives pair by pair."""
    from gimbal_plant.urdf import joint_rotations, joint_rotations_rows

    rng = np.random.default_rng(5)
    eta, eps = rng.uniform(-50.0, 50.0, 5000), rng.uniform(-1.6, 1.6, 5000)
    eta[:3], eps[:3] = (0.0, -0.0, math.pi), (1e-300, -math.pi / 2, 7.0)
    columns = np.array(joint_rotations_rows(eta.tolist(), eps.tolist())).T
    pairs = np.array(
        [sum(joint_rotations(a, b), ()) for a, b in zip(eta.tolist(), eps.tolist(), strict=True)]
    )
    assert columns.view(np.int64).tolist() == pairs.view(np.int64).tolist()
    rows = tf.joint_tf_rows(np.arange(50) * 10**7, eta[:50], eps[:50])
    assert [r.tobytes() for r in rows] == [tf.joint_tf(k * 10**7, eta[k], eps[k]) for k in range(50)]
