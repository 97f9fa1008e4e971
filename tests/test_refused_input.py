"""Refused input is no input: a stream of refused voltages (NaN, infinite, over the limit) does not
keep the realtime plant's watchdog from engaging, per joint; /diagnostics says so."""

from __future__ import annotations

import math
import time

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from sensor_msgs.msg import JointState
from test_nodes_by_hand import _start

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _ticks(probe) -> int:
    return max((int(v) for v in probe.diag_values("plant", "ticks")), default=0)


def _stream_until(probe, pub, effort, done, max_s: float) -> None:
    """Publish ``effort`` for both joints about every 10 ms until ``done()`` or ``max_s``."""
    end = time.monotonic() + max_s
    while time.monotonic() < end and not done():
        pub.publish(JointState(name=["azimuth", "elevation"], effort=effort))
        probe.spin(0.01)


def _connect(ros_procs, probe):
    _start(ros_procs, "plant", f"watchdog_periods:={PERIODS}", "control_rate:=200.0")
    pub = probe.node.create_publisher(JointState, "/gimbal/motor/voltage", 10)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and pub.get_subscription_count() == 0:
        probe.spin(0.1)
    return pub


PERIODS = 20


def _engaged(probe) -> bool:
    states = probe.diag_values("plant", "watchdog")
    return bool(states) and states[-1].startswith("engaged")


@pytest.mark.parametrize("bad", [math.nan, math.inf, 1e6], ids=["nan", "inf", "over-limit"])
def test_only_refused_voltages_trip_the_watchdog(ros_procs, probe, bad):
    pub = _connect(ros_procs, probe)
    # Good commands for 3 watchdog windows of the plant's own ticks (a loaded machine ticks slowly).
    _stream_until(probe, pub, [1.0, 10.0], lambda: _ticks(probe) > 3 * PERIODS, 30)
    assert probe.diag_values("plant", "watchdog")[-1] == "ok", probe.diag_values("plant", "watchdog")
    t0 = _ticks(probe)
    probe.diags.clear()
    # Only refused values from now on, as often as good ones came.
    tripped = lambda: _engaged(probe) or _ticks(probe) > t0 + 3 * PERIODS  # noqa: E731
    _stream_until(probe, pub, [bad, bad], tripped, 30)
    assert _engaged(probe), (probe.diag_values("plant", "watchdog"), _ticks(probe) - t0)
    assert (
        "azimuth" in probe.diag_values("plant", "watchdog")[-1]
        and "elevation" in probe.diag_values("plant", "watchdog")[-1]
    )
    warned = [s.message for d in probe.diags for s in d.status if s.level == DiagnosticStatus.WARN]
    assert any("watchdog" in m for m in warned), warned


def test_a_joint_with_only_refused_voltages_is_starved_alone(ros_procs, probe):
    pub = _connect(ros_procs, probe)
    _stream_until(probe, pub, [1.0, 1.0], lambda: _ticks(probe) > 3 * PERIODS, 30)
    t0 = _ticks(probe)
    probe.diags.clear()
    _stream_until(
        probe, pub, [1.0, math.nan], lambda: _engaged(probe) or _ticks(probe) > t0 + 3 * PERIODS, 30
    )
    states = probe.diag_values("plant", "watchdog")
    assert _engaged(probe) and "elevation" in states[-1] and "azimuth" not in states[-1], states
