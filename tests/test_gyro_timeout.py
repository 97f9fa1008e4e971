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
    got: list[int] = []  # each sample's stamp: the gyro's wall clock when it published it
    probe.node.create_subscription(
        Imu, "/gimbal/gyro", lambda m: got.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec), qos
    )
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

    def feed_until(enough, max_s: float, value: float = 0.1) -> None:
        """Rates until ``enough()`` (a loaded machine runs the gyro slowly: a count is waited for)."""
        end = time.monotonic() + max_s
        while time.monotonic() < end and not enough():
            feed(0.1, value)

    n = len(got)
    feed_until(lambda: len(got) - n > 50, 30)
    assert len(got) - n > 50, len(got) - n
    # Silence: after rate_timeout_periods (20) the gyro stops and counts every sample it does not
    # publish. Judged by the gyro's own stamps (its wall clock here): no sample is stamped after the
    # diagnostics that first counted 50 stale samples (this process may take both late under load).
    probe.diags.clear()
    end = time.monotonic() + 30
    while time.monotonic() < end and not ((_stale_count(probe) or 0) > 50):
        probe.spin(0.1)
    assert (_stale_count(probe) or 0) > 50
    counted_at = min(
        d.header.stamp.sec * 10**9 + d.header.stamp.nanosec
        for d in probe.diags
        for s in d.status
        if s.name.endswith("gyro")
        for kv in s.values
        if kv.key == "stale_rate_samples" and int(kv.value) > 50
    )
    assert any(
        s.level == DiagnosticStatus.WARN and "true rate stale" in s.message
        for d in probe.diags
        for s in d.status
    )
    # A refused rate (NaN) is no rate: still silent.
    feed(1.0, math.nan)
    probe.spin(0.5)  # samples still in flight arrive
    late = [t for t in got if t > counted_at]
    assert not late, f"{len(late)} gyro samples published after 50 were withheld for a stale true rate"
    # Fresh rates again: it publishes again.
    feed_until(lambda: sum(t > counted_at for t in got) > 50, 30)
    assert sum(t > counted_at for t in got) > 50
