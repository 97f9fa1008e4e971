"""The lockstep node graph equals the in-process engine bit for bit with every feature beyond the
paper's rigid gimbal on at once, both loops: the structural modes, the cable restraint, the transport
delays and the loop filters (each has its own check; together they share the plant's RK4 substeps,
the delay lines and the filters' states within one step)."""

from __future__ import annotations

import pytest
from delays_on import DELAYS_ON
from graph_vs_engine import GRAPH_KINDS, assert_graph_equals_engine
from loop_filters import FILTERS_ON
from structure_modes import STRUCTURE_ON
from test_graph_cable import CABLE_ON

pytestmark = [pytest.mark.ros, pytest.mark.slow]

EVERY_FEATURE = {
    "plant": {**STRUCTURE_ON, **CABLE_ON, **DELAYS_ON["plant"]},
    "gyro": DELAYS_ON["gyro"],
    "controller": {**FILTERS_ON, **DELAYS_ON["controller"]},
}


@GRAPH_KINDS
def test_graph_equals_engine_with_every_feature_on(ros_domain, tmp_path, loop, composed):
    assert_graph_equals_engine(tmp_path, loop, composed, EVERY_FEATURE)
