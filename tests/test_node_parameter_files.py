"""Every parameter a node declares is in its package's YAML parameter files, at its default.

A user tunes a node from these files (docs/nodes.md, "Parameters"); a parameter that exists only
in code would be invisible to them, and a file whose value differs from the code's default would
say one thing and do another.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from gimbal_common.params import read_ros_params
from gimbal_control.controller_node import ControllerNode
from gimbal_plant.base_motion_node import BaseMotionNode
from gimbal_plant.plant_node import PlantNode
from gimbal_sensors.gyro_node import GyroNode

pytestmark = pytest.mark.ros

SRC = Path(__file__).resolve().parents[1] / "src"
FILES = {
    PlantNode: ["gimbal_plant/config/plant.yaml", "gimbal_plant/config/plant_node.yaml"],
    BaseMotionNode: ["gimbal_plant/config/base_motion.yaml"],
    GyroNode: ["gimbal_sensors/config/gyro.yaml", "gimbal_sensors/config/gyro_node.yaml"],
    ControllerNode: ["gimbal_control/config/controller.yaml", "gimbal_control/config/controller_node.yaml"],
}
ROS_OWN = {"use_sim_time", "start_type_description_service"}  # declared by rclpy itself


def _plain(v):
    if isinstance(v, (list, tuple)) or type(v).__name__ == "array":
        return [_plain(x) for x in v]
    return float(v) if isinstance(v, int) and not isinstance(v, bool) else v


@pytest.mark.parametrize("node_class", list(FILES), ids=lambda c: c.__name__)
def test_parameter_files_hold_every_declared_parameter_at_its_default(context, node_class):
    filed: dict[str, object] = {}
    for rel in FILES[node_class]:
        flat = read_ros_params(SRC / rel)
        overlap = set(filed) & set(flat)
        assert not overlap, f"{rel} repeats {sorted(overlap)}"
        filed.update(flat)
    node = node_class(context=context)
    try:
        declared = {name: p.value for name, p in node._parameters.items() if name not in ROS_OWN}
    finally:
        node.destroy_node()
    assert sorted(set(declared) - set(filed)) == [], "declared by the node but in no parameter file"
    assert sorted(set(filed) - set(declared)) == [], "in a parameter file but not declared by the node"
    for name, value in declared.items():
        a, b = _plain(value), _plain(filed[name])
        same = math.isclose(a, b, rel_tol=1e-15) if isinstance(a, float) and isinstance(b, float) else a == b
        assert same, f"{name}: node default {a!r}, file {b!r}"
