"""Faults in the lockstep node graph equal the engine's (gimbal_common.faults; each node applies the
fault row of its step through the kernels the engine's loop calls), and a scenario's node_kill
fails the graph run naming the node."""

from __future__ import annotations

import numpy as np
import pytest
from gimbal_common.timebase import step_time
from run_procs import recorded_diagnostics
from test_graph_lockstep import _assert_same

from gimbal_ws.common.errors import RunFailed
from gimbal_ws.engine.run import run_engine
from gimbal_ws.graph.runner import run_graph
from gimbal_ws.rundata.load import load_traces
from gimbal_ws.rundata.runconfig import from_scenario
from gimbal_ws.scenario.loader import load_scenario_text

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SCENARIO = """
version: 1
name: faults_short
duration: 0.45 s
control_rate: 1000 Hz
loop: cascade
mode: stabilization
start: stabilized
commands:
  elevation: {rate: {step: {at: 0 s, to: 10 deg/s}}}
  azimuth: {rate: {step: {at: 0 s, to: 10 deg/s}}}
base:
  angular_rate:
    j: {sinusoid: {amplitude: 5 deg/s, frequency: 2 Hz}}
  linear_accel:
    i: 30 g
faults:
  - {kind: gyro_stuck, at: 0.05 s, duration: 0.03 s}
  - {kind: gyro_bias, at: 0.1 s, duration: 0.05 s, bias: [0 deg/s, 2 deg/s, -2 deg/s]}
  - {kind: gyro_noise, at: 0.17 s, duration: 0.05 s, sigma: 0.5 deg/s, seed: 7}
  - {kind: pickoff_failure, at: 0.24 s, duration: 0.02 s}
  - {kind: motor_open, at: 0.28 s, duration: 0.04 s, joints: [elevation]}
  - {kind: command_loss, at: 0.35 s, duration: 0.02 s}
  - {kind: gyro_dropout, at: 0.38 s, duration: 0.04 s}
  - {kind: stuck_rotor, at: 0.42 s, duration: 0.02 s, joints: [elevation]}
"""


@pytest.mark.parametrize("loop", ["cascade", "traditional"])
def test_graph_equals_engine_under_every_fault(ros_domain, tmp_path, loop):
    config = from_scenario(load_scenario_text(SCENARIO), loop)
    result = run_graph(config, tmp_path / "graph")
    assert all(code == 0 for code in result.exit_codes.values())
    graph = load_traces(result.bag)
    engine = run_engine(config)
    _assert_same(graph, engine, 0.0)  # bit for bit
    clean = from_scenario(load_scenario_text(SCENARIO), loop)
    clean.faults = []
    # the faults changed the run (so the comparison is not between two fault-free runs)
    assert np.nanmax(np.abs(engine.gyro - run_engine(clean).gyro)) > 0.01
    # the dropout: samples missing, then steps without a command, in both
    assert np.isnan(graph.gyro).all(axis=1).sum() == 40 and np.isnan(graph.voltage).all(axis=1).sum() == 35
    # each node that applies a fault said so on /diagnostics at its first step, stamped with it
    diags = recorded_diagnostics(result.bag)
    applied = {"gyro_stuck": "gyro", "gyro_dropout": "gyro", "pickoff_failure": "controller"}
    applied |= {"motor_open": "plant", "stuck_rotor": "plant"}
    for kind, node in applied.items():
        f = next(f for f in config.fault_list() if f.kind == kind)
        k0 = next(k for k in range(config.n_steps) if f.active(step_time(k, config.dt)))
        said = [d for d in diags[node] if f"fault.{kind}" in d[3]]
        assert said and f"fault active: {kind}" in said[0][2], (node, kind, said[:1])
        assert said[0][0] == k0 * config.dt_ns and said[0][3][f"fault.{kind}"].startswith(f.window())
    assert diags["plant"][-1][3]["watchdog_trips"] == "2"  # the dropout: 0 V on both joints, once


@pytest.mark.parametrize("composed", [False, True], ids=["processes", "composed"])
def test_node_kill_fails_the_graph_run_naming_the_node(ros_domain, tmp_path, composed):
    """At its simulated step, however fast the machine: the lockstep graph holds there, so the
    recording ends at the kill's step whichever node it was."""
    text = SCENARIO.replace("faults:\n", "faults:\n  - {kind: node_kill, node: gyro, at: 0.2 s}\n")
    config = from_scenario(load_scenario_text(text), "cascade")
    with pytest.raises(RunFailed, match="gyro") as failed:
        run_graph(config, tmp_path / "graph", composed=composed)
    assert ("-9" in str(failed.value)) != composed, str(failed.value)
    if not composed:  # the recorder outlived the kill and closed the bag (composed: killed too)
        t = load_traces(tmp_path / "graph" / config.run_name).t
        assert 0.15 < t[-1] <= 0.2 + 1.5 * config.dt, t[-1]


@pytest.mark.parametrize("composed", [False, True], ids=["processes", "composed"])
def test_a_kill_at_a_step_happens_in_a_run_faster_than_its_progress_reports(ros_domain, tmp_path, composed):
    """``kill_after_steps`` (the chaos tests' kill) is a node_kill at its simulated step: a run of
    450 steps is done long before a progress report every 0.5 s would come at step 200."""
    config = from_scenario(load_scenario_text(SCENARIO), "cascade")
    config.faults = []
    victim = "composed" if composed else "gyro"
    with pytest.raises(RunFailed, match=f"node {victim} .*exited with code -9") as failed:
        run_graph(config, tmp_path / "graph", composed=composed, kill_after_steps=(victim, 200))
    if not composed:  # the held graph's recording ends at the kill's step
        t = load_traces(tmp_path / "graph" / config.run_name).t
        assert 0.15 < t[-1] <= 0.2 + 1.5 * config.dt, (t[-1], str(failed.value))
