"""The lockstep node graph equals the in-process engine bit for bit with the cable restraint on both
joints, both loops: the plant node steps the same joint-torque kernel (gimbal_plant.kernels.
cable_torque) through GimbalPlant as the engine's compiled loop."""

from __future__ import annotations

import pytest
from graph_vs_engine import GRAPH_KINDS, assert_graph_equals_engine

pytestmark = [pytest.mark.ros, pytest.mark.slow]
CABLE_ON = {
    "cable.azimuth.stiffness": 0.8, "cable.azimuth.damping": 0.004, "cable.azimuth.neutral": 0.05,
    "cable.elevation.stiffness": 1.2, "cable.elevation.damping": 0.006, "cable.elevation.neutral": -0.1,
}  # fmt: skip


@GRAPH_KINDS
def test_graph_equals_engine_with_cable_restraint(ros_domain, tmp_path, loop, composed):
    assert_graph_equals_engine(tmp_path, loop, composed, {"plant": CABLE_ON})
