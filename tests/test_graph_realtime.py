"""The runner's realtime mode: nodes on their own timers, as on hardware (not repeatable)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gimbal_ws.graph import run_graph
from gimbal_ws.loader import load_traces
from gimbal_ws.runconfig import from_scenario
from gimbal_ws.scenario.loader import load_scenario

REPO = Path(__file__).resolve().parents[1]
pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_realtime_run_records_the_whole_run_and_follows_the_command(ros_domain, tmp_path):
    config = from_scenario(load_scenario(REPO / "scenarios" / "test1_S2.yaml"), "traditional")
    config.duration = 2.0
    config.control_rate = 200.0  # the loop is rate-agnostic; 200 Hz keeps a loaded 2-core CI honest
    result = run_graph(config, tmp_path, mode="realtime")
    assert all(code == 0 for code in result.exit_codes.values())
    n = config.n_steps
    # The start gate makes the recording begin with the plant's first sample.
    assert result.recorded["/gimbal/joint_states"] >= 0.99 * n
    traces = load_traces(result.bag).held()
    assert traces.t[0] == 0.0
    el = np.degrees(traces.los_rate[:, 1])
    assert abs(np.mean(el[-40:]) - 10.0) < 1.0  # 10 deg/s command, traditional loop
