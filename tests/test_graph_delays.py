"""The lockstep node graph equals the in-process engine bit for bit with a transport delay on every
delayed signal (the gyro's axes, the pick-off, the drive's voltage), both loops: the gyro, controller
and plant nodes hold the same delay lines (gimbal_common.delay_line) through RateGyro, RatePickoff
and GimbalPlant as the engine's loop. And in both recordings the gyro's output is the undelayed
gyro model's on the recorded true rate, shifted by exactly its delay."""

from __future__ import annotations

import pytest
from delays_on import DELAYS_ON
from graph_vs_engine import GRAPH_KINDS, assert_graph_equals_engine
from test_delays import assert_gyro_shifted

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@GRAPH_KINDS
def test_graph_equals_engine_with_transport_delays(ros_domain, tmp_path, loop, composed):
    engine, graph = assert_graph_equals_engine(tmp_path, loop, composed, DELAYS_ON)
    for traces in (engine, graph):
        assert_gyro_shifted(traces)
