"""The lockstep node graph equals the in-process engine bit for bit with a structural mode on each
axis, both loops: the plant node steps the two-inertia plant (gimbal_plant.kernels.structure) through
GimbalPlant and publishes the motor side in /gimbal/joint_states, the controller node's pick-off reads
it (gimbal_sensors.kernels.motor_side_rates), as the engine's compiled loop does."""

from __future__ import annotations

import pytest
from graph_vs_engine import GRAPH_KINDS, assert_graph_equals_engine
from structure_modes import STRUCTURE_ON

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@GRAPH_KINDS
def test_graph_equals_engine_with_structural_mode(ros_domain, tmp_path, loop, composed):
    assert_graph_equals_engine(tmp_path, loop, composed, {"plant": STRUCTURE_ON})
