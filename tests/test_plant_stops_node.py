"""The plant node reports saturation and hard-stop contact on /diagnostics: a by-hand plant driven
into its elevation stop by a constant over-limit voltage counts seconds saturated and at the stop."""

from __future__ import annotations

import time

import pytest
from sensor_msgs.msg import JointState
from test_nodes_by_hand import _start

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _latest(probe, key: str) -> float:
    values = probe.diag_values("plant", key)
    return float(values[-1]) if values else 0.0


def test_plant_diagnostics_count_saturation_and_the_stop(ros_procs, probe):
    _start(ros_procs, "plant", "control_rate:=200.0", "watchdog_periods:=1000")
    pub = probe.node.create_publisher(JointState, "/gimbal/motor/voltage", 10)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and pub.get_subscription_count() == 0:
        probe.spin(0.1)
    # 40 V (accepted: below max_input_voltage, clipped to the 27 V limit) drives the elevation into
    # its stop within ~0.2 s of simulated time; wait on the plant's own counters, bounded.
    end = time.monotonic() + 60
    while time.monotonic() < end and _latest(probe, "at_stop_s.elevation") <= 0.5:
        pub.publish(JointState(name=["azimuth", "elevation"], effort=[0.0, 40.0]))
        probe.spin(0.01)
    assert _latest(probe, "at_stop_s.elevation") > 0.5, probe.diag_values("plant", "at_stop_s.elevation")
    assert _latest(probe, "saturated_s.elevation") > _latest(probe, "at_stop_s.elevation")
    assert _latest(probe, "saturated_s.azimuth") == 0.0 and _latest(probe, "at_stop_s.azimuth") == 0.0
    assert _latest(probe, "current_limited_s.elevation") == 0.0
