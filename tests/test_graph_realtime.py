"""The runner's realtime mode: nodes on their own timers, as on hardware (not repeatable)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gimbal_ws.graph.realtime_report import DEGRADED_FRACTION
from gimbal_ws.graph.runner import run_graph
from gimbal_ws.rundata.load import load_traces
from gimbal_ws.rundata.runconfig import from_scenario
from gimbal_ws.scenario.loader import load_scenario

REPO = Path(__file__).resolve().parents[1]
pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.mark.parametrize("composed", [False, True], ids=["per-node", "composed"])
def test_realtime_run_records_the_whole_run_and_follows_the_command(ros_domain, tmp_path, composed):
    """What a realtime run guarantees, however loaded the machine: clean exits, a recording that
    starts at the plant's first sample, and a realtime report whose counts are the runner's and the
    recording's. Tracking is judged only when the run reports itself not degraded (a starved run's
    loop may be late by design: the report then says why, and that is what is checked). Composed,
    the bag is written by the recorder's own process (gimbal_ws.recording.writer_process)."""
    config = from_scenario(load_scenario(REPO / "scenarios" / "test1_S2.yaml"), "traditional")
    config.duration = 2.0
    config.control_rate = 200.0  # the loop is rate-agnostic; 200 Hz keeps a loaded 2-core CI honest
    result = run_graph(config, tmp_path, mode="realtime", composed=composed)
    assert all(code == 0 for code in result.exit_codes.values())
    n = config.n_steps
    assert result.recorded["/tf"] == result.recorded["/gimbal/joint_states"]  # derived, one each
    traces = load_traces(result.bag).held()
    assert traces.t[0] == 0.0  # the start gate: the recording begins with the plant's first sample
    report = result.extra["realtime"]
    joints = report.topics["/gimbal/joint_states"]
    assert joints.expected == n and report.ticks > 0
    for topic, counts in report.topics.items():  # the report's counts are the runner's
        assert (counts.sent, counts.recorded) == (result.sent.get(topic, 0), result.recorded.get(topic, 0))
    problems = report.problems()
    assert report.degraded == bool(problems)
    if report.degraded:
        # every shortfall beyond 1 % is named, and nothing is named that is within it
        for topic, c in report.topics.items():
            short = c.lost > DEGRADED_FRACTION * c.sent or c.unsent > DEGRADED_FRACTION * c.expected
            named = any(p.startswith(f"{topic} ") for p in problems)
            assert named == short, (topic, c, problems)
        pytest.skip(f"degraded realtime run (tracking not judged): {'; '.join(problems)}")
    assert joints.recorded >= 0.99 * n
    el = np.degrees(traces.los_rate[:, 1])
    assert abs(np.mean(el[-40:]) - 10.0) < 1.0  # 10 deg/s command, traditional loop
