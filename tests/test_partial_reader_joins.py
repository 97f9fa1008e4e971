"""A third-party node that reads only some of the graph's topics joins the lockstep graph without
overrides (docs/third_party_controller.md): the base-motion and gyro nodes derive what they wait for
from who announced (``await_matched: [auto]``), so nobody waits for a reader of
/gimbal/cmd/los_rate that this controller does not have (the base-motion node used to wait for one
subscriber of the command forever, and the plant for it), and the gyro is waited for until it has
matched this controller's subscription."""

from __future__ import annotations

import os
import signal
import sys

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

# Plain rclpy, typed standard messages, no project import: reads the gyro and the joint states (no
# command, no true rate), answers every joint state with zero volts.
PARTIAL_CONTROLLER = """
import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String

rclpy.init()
node = Node("partial_controller")
loop = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE)
pub = node.create_publisher(JointState, "/gimbal/motor/voltage", loop)


def on_joints(msg):
    out = JointState(name=["azimuth", "elevation"], effort=[0.0, 0.0])
    out.header.stamp = msg.header.stamp
    pub.publish(out)


node.create_subscription(JointState, "/gimbal/joint_states", on_joints, loop)
node.create_subscription(Imu, "/gimbal/gyro", lambda _msg: None, loop)
ready_qos = QoSProfile(
    depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
ready = node.create_publisher(String, "/gimbal/lockstep/ready", ready_qos)
announced = []


def check():
    if not announced and pub.get_subscription_count() >= max(1, node.count_subscribers(pub.topic_name)):
        ready.publish(String(data="partial_controller /gimbal/gyro /gimbal/joint_states"))
        announced.append(True)


node.create_timer(0.02, check)
try:
    rclpy.spin(node)
except KeyboardInterrupt:
    pass
"""


def test_a_controller_reading_only_the_gyro_and_joint_states_joins_lockstep_without_overrides(ros_procs):
    common = ["-p", "mode:=lockstep", "-p", "duration:=0.2"]
    nodes = [
        ros_procs.start([exe, "--ros-args", *common])
        for exe in ("plant_node", "gyro_node", "base_motion_node")
    ]
    controller = ros_procs.start([sys.executable, "-c", PARTIAL_CONTROLLER])
    try:
        for proc in nodes:  # each exits 0 once its last step is done: the plant only if it started
            try:
                code = proc.wait(timeout=120)
            except Exception:
                code = None
            assert code == 0, (proc.args, proc.stdout.read() if code is not None else "still running")
    finally:
        if controller.poll() is None:
            os.killpg(controller.pid, signal.SIGINT)
        controller.wait(timeout=30)
