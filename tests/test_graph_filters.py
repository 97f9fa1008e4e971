"""The lockstep node graph equals the in-process engine bit for bit with the loop filters on (a
notch and a low-pass on both channels), both loops: the controller node runs the same filter
kernels (gimbal_control.kernels.biquad_step) through the core classes as the engine's loop."""

from __future__ import annotations

import pytest
from graph_vs_engine import GRAPH_KINDS, assert_graph_equals_engine
from loop_filters import FILTERS_ON

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@GRAPH_KINDS
def test_graph_equals_engine_with_loop_filters(ros_domain, tmp_path, loop, composed):
    assert_graph_equals_engine(tmp_path, loop, composed, {"controller": FILTERS_ON})
