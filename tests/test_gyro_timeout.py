"""The realtime gyro does not measure a frozen rate: once no accepted true rate has arrived for
``rate_timeout_periods`` it publishes nothing, says so on /diagnostics, and resumes with fresh rates
(a dead plant must not look like a still gimbal to the controller)."""

from __future__ import annotations

import math
import time

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu
from test_nodes_by_hand import _start

pytestmark = [pytest.mark.ros, pytest.mark.slow]
RATE = 200.0


def _stale_count(probe) -> int | None:
    return probe.last_count("gyro", "stale_rate_samples")


def test_gyro_stops_publishing_while_the_true_rate_is_stale(ros_procs, probe):
    # No plant here: the gyro on the wall clock (by hand it follows the plant's /clock by default).
    _start(ros_procs, "gyro", f"sample_rate:={RATE}", "use_sim_time:=false")
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    rate_pub = probe.node.create_publisher(Vector3Stamped, "/gimbal/los_rate", qos)
    got: list[float] = []
    probe.node.create_subscription(Imu, "/gimbal/gyro", lambda m: got.append(time.monotonic()), qos)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and (rate_pub.get_subscription_count() == 0 or not got):
        probe.spin(0.1)  # until both directions are matched (before any rate it measures zero)

    def feed(seconds: float, value: float = 0.1) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            msg = Vector3Stamped()
            msg.vector.y = value
            rate_pub.publish(msg)
            probe.spin(1 / RATE)

    n = len(got)
    feed(2.0)
    assert len(got) - n > 50, len(got) - n
    # Silence: within rate_timeout_periods (20 = 0.1 s) the gyro stops; 0.5 s leaves room for load.
    probe.diags.clear()
    stopped_at = time.monotonic()
    end = stopped_at + 10
    while time.monotonic() < end and not ((_stale_count(probe) or 0) > 50):
        probe.spin(0.1)
    late = [t for t in got if t > stopped_at + 0.5]
    assert not late, f"{len(late)} gyro samples published from a true rate over 0.5 s old"
    assert (_stale_count(probe) or 0) > 50
    assert any(
        s.level == DiagnosticStatus.WARN and "true rate stale" in s.message
        for d in probe.diags
        for s in d.status
    )
    # A refused rate (NaN) is no rate: still silent.
    n = len(got)
    feed(1.0, math.nan)
    assert len(got) == n
    # Fresh rates again: it publishes again.
    feed(2.0)
    assert len(got) - n > 50
