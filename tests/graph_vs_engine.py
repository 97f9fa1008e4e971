"""The check behind each "the graph equals the engine bit for bit with feature X on" test: test2_a2
for 0.3 s with its parameter sections (plant, gyro, controller) updated by ``changes``, through the
lockstep node graph and the in-process engine, every recorded array equal; and the feature acted
(the voltages differ from the same run without it)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gimbal_ws.engine.run import run_engine
from gimbal_ws.graph.runner import run_graph
from gimbal_ws.rundata.load import load_traces
from gimbal_ws.rundata.runconfig import RunConfig, from_scenario
from gimbal_ws.rundata.traces import RunTraces
from gimbal_ws.scenario.loader import load_scenario

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "test2_a2.yaml"

# The graphs each check runs: both loops composed, and the cascade one process per node.
GRAPH_KINDS = pytest.mark.parametrize(
    ("loop", "composed"), [("cascade", True), ("traditional", True), ("cascade", False)]
)  # fmt: skip


def _config(loop: str) -> RunConfig:
    config = from_scenario(load_scenario(SCENARIO), loop)
    config.duration = 0.3
    return config


def assert_graph_equals_engine(
    tmp_path: Path, loop: str, composed: bool, changes: dict[str, dict[str, Any]]
) -> tuple[RunTraces, RunTraces]:
    """The engine's and the graph's traces of the run (equal: asserted)."""
    config = _config(loop)
    for section, settings in changes.items():
        setattr(config, section, {**getattr(config, section), **settings})
    result = run_graph(config, tmp_path / "graph", composed=composed)
    assert result.exit_codes and all(code == 0 for code in result.exit_codes.values())
    graph = load_traces(result.bag)
    engine = run_engine(config)
    for field, x in engine.arrays().items():
        y = graph.arrays()[field]
        assert x.shape == y.shape, field
        assert np.array_equal(x, y, equal_nan=True), (field, np.nanmax(np.abs(x - y)))
    assert np.abs(engine.voltage - run_engine(_config(loop)).voltage).max() > 0.01  # the feature acted
    return engine, graph
