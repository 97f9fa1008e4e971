"""The QoS of the graph's topics as plain data, without rclpy: what each profile of
``gimbal_common.ros.qos`` sets (history, depth, reliability, durability; every other policy is
rclpy's default). ``gimbal_common.ros.qos`` builds its rclpy profiles from these, and a recording
written without ROS (the engine's, gimbal_ws.recording.qos.offered) says what the nodes offer
without importing rclpy (0.1-0.3 s of a command). The reasons for each choice: gimbal_common.ros.qos.
"""

from __future__ import annotations

from dataclasses import dataclass

from gimbal_common.ros import topics


@dataclass(frozen=True)
class QosSpec:
    """The policies a profile sets, as rclpy names them (lower case)."""

    depth: int
    history: str = "keep_last"
    reliability: str = "reliable"
    durability: str = "volatile"


LOOP_DEPTH = 10000
REALTIME_READER_DEPTH = 10

LOOP = QosSpec(depth=LOOP_DEPTH)
CLOCK = QosSpec(depth=LOOP_DEPTH)
READY = QosSpec(depth=10, durability="transient_local")
REALTIME_READER = QosSpec(depth=REALTIME_READER_DEPTH)
DIAGNOSTICS = QosSpec(depth=10)


def of_topic(topic: str) -> QosSpec:
    """The profile the graph's nodes publish ``topic`` with (the engine records the same)."""
    if topic == topics.CLOCK:
        return CLOCK
    if topic == topics.DIAGNOSTICS:
        return DIAGNOSTICS
    return LOOP
