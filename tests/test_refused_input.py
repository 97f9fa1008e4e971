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
    return probe.most("plant", "ticks")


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
MAX_S = 60  # wall-clock bound of each wait (a loaded 2-core machine: the plant ticks slowly)


def _state(probe) -> str:
    states = probe.diag_values("plant", "watchdog")
    return states[-1] if states else ""


def _refused(probe) -> int:
    return probe.most("plant", "refused /gimbal/motor/voltage")


def _run_on(probe, pub, effort, ticks: int) -> list[str]:
    """Keep publishing ``effort`` until the plant reports ``ticks`` more ticks than now (its own
    clock: on a loaded machine it ticks slowly); the watchdog states it reported meanwhile."""
    start = _ticks(probe)
    probe.diags.clear()
    _stream_until(probe, pub, effort, lambda: _ticks(probe) > start + ticks, MAX_S)
    assert _ticks(probe) > start + ticks, "the plant did not report its ticks"
    return probe.diag_values("plant", "watchdog")


def _good_then(ros_procs, probe, good, bad) -> tuple:
    """Good commands until the plant says its watchdog is ok after 3 windows of its ticks, then
    ``bad`` until the watchdog engages (bounded); the publisher."""
    pub = _connect(ros_procs, probe)
    ok = lambda: _ticks(probe) > 3 * PERIODS and _state(probe) == "ok"  # noqa: E731
    _stream_until(probe, pub, good, ok, MAX_S)
    assert ok(), probe.diag_values("plant", "watchdog")
    probe.diags.clear()
    _stream_until(probe, pub, bad, lambda: _state(probe).startswith("engaged"), MAX_S)
    return pub


@pytest.mark.parametrize("bad", [math.nan, math.inf, 1e6], ids=["nan", "inf", "over-limit"])
def test_only_refused_voltages_trip_the_watchdog(ros_procs, probe, bad):
    pub = _good_then(ros_procs, probe, [1.0, 10.0], [bad, bad])
    state = _state(probe)
    assert state.startswith("engaged") and "azimuth" in state and "elevation" in state, state
    warned = [s.message for d in probe.diags for s in d.status if s.level == DiagnosticStatus.WARN]
    assert any("watchdog" in m for m in warned), warned
    # What is guaranteed however loaded the machine (a starved publisher also trips the watchdog,
    # by silence): refused voltages never feed it. While only they come, for 3 more windows of the
    # plant's ticks, it stays engaged on both joints, and the plant counts them refused.
    refused = _refused(probe)
    states = _run_on(probe, pub, [bad, bad], 3 * PERIODS)
    assert states and all(s.startswith("engaged") and "azimuth" in s and "elevation" in s for s in states), (
        states
    )
    assert _refused(probe) > refused


def test_a_joint_with_only_refused_voltages_is_starved_alone(ros_procs, probe):
    pub = _good_then(ros_procs, probe, [1.0, 1.0], [1.0, math.nan])
    # a starved publisher may engage both joints for a moment (silence); the azimuth's good values
    # release it, the elevation's refused ones never do: over 3 more windows, elevation alone
    elevation_only = lambda s: s.startswith("engaged") and "elevation" in s and "azimuth" not in s  # noqa: E731
    _stream_until(probe, pub, [1.0, math.nan], lambda: elevation_only(_state(probe)), MAX_S)
    assert elevation_only(_state(probe)), probe.diag_values("plant", "watchdog")
    states = _run_on(probe, pub, [1.0, math.nan], 3 * PERIODS)
    assert states and all(s.startswith("engaged") and "elevation" in s for s in states), states
    assert elevation_only(states[-1]), states
