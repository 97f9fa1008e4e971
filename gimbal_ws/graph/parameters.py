"""What one graph run gives its nodes, computed once (``plan_run``): each node's parameters and the
messages a completed lockstep run publishes per topic, both from the node/port table."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from gimbal_common.faults import diagnostics_events, dropped_samples, withheld_commands
from gimbal_common.ros import ports, topics
from gimbal_common.timeouts import GYRO_TIMEOUT_PERIODS

from gimbal_ws.common.errors import UserError
from gimbal_ws.rundata.runconfig import RunConfig

# Real-time runs: every node's process on SCHED_FIFO at this priority (gimbal_common.ros.scheduling:
# where not permitted, normal priority and the run's report says so); PRIORITY_ENV overrides it.
REALTIME_PRIORITY = 50
PRIORITY_ENV = "GIMBAL_REALTIME_PRIORITY"


def realtime_priority() -> int:
    """The SCHED_FIFO priority of a real-time run's nodes: ``PRIORITY_ENV`` if set (0: the normal
    policy), else REALTIME_PRIORITY."""
    text = os.environ.get(PRIORITY_ENV, "").strip()
    if not text:
        return REALTIME_PRIORITY
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 99:
        raise UserError(f"{PRIORITY_ENV}={text!r}: expected an integer 0..99 (0: normal priority)")
    return value


@dataclass(frozen=True)
class RunPlan:
    """``node_params``: ``config.node_parameters(mode)``, the parameters the recording holds;
    ``params``: those plus the runner's own, per node (its parameter file); ``expected``: the
    messages a completed run publishes per topic (lockstep: exactly; realtime: what it should
    send); ``metadata``: the recording's metadata records (``RunConfig.metadata`` of
    ``node_params``, and the run's time mode)."""

    node_params: dict[str, dict[str, Any]]
    params: dict[str, dict[str, Any]]
    expected: dict[str, int]
    metadata: dict[str, dict[str, str]]


def plan_run(
    config: RunConfig, mode: str, timeout: float, executor: str, recorded: bool, composed: bool = False
) -> RunPlan:
    """The parameters, expected counts and recording metadata of one run of ``config`` in ``mode``
    (the runner's and ``gimbal-ws up``'s), ``composed`` or one process per node."""
    node_params = config.node_parameters(mode)
    params = run_parameters(config, mode, timeout, executor, recorded, node_params, composed)
    metadata = config.metadata(node_params)
    metadata["run"]["time_mode"] = mode
    expected = expected_counts(config, list(node_params))
    if mode == "realtime":
        expected = realtime_expected(config, node_params, expected)
    return RunPlan(node_params, params, expected, metadata)


def realtime_expected(
    config: RunConfig, node_params: Mapping[str, Mapping[str, Any]], expected: Mapping[str, int]
) -> dict[str, int]:
    """What a realtime run should send: the lockstep counts less the voltage commands each
    controller withholds by design while a scenario's gyro_dropout keeps its gyro stale (a realtime
    controller skips those plant samples, a lockstep one answers every step), so a run is degraded
    by what the graph lost, not by what its own fault withholds."""
    out = dict(expected)
    faults = config.fault_list()
    shape = config.port_shape()
    for node, p in node_params.items():
        if ports.role_of(node) != "controller" or topics.MOTOR_VOLTAGE not in ports.publishes(node, shape):
            continue
        timeout = int(p.get("gyro_timeout_periods", GYRO_TIMEOUT_PERIODS))
        withheld = withheld_commands(faults, config.n_steps, config.dt, timeout)
        out[topics.MOTOR_VOLTAGE] = out.get(topics.MOTOR_VOLTAGE, 0) - withheld
    return out


def await_matched(config: RunConfig, nodes: Sequence[str], recorded: bool) -> dict[str, list[str]]:
    """Per node: the subscriptions each of its publishers must have matched before step 0, so that
    no first message is lost (the recorder counts as one subscriber of every recorded topic)."""
    return ports.await_matched(nodes, config.port_shape(), recorded)


def expected_counts(config: RunConfig, nodes: Sequence[str]) -> dict[str, int]:
    """Messages a completed lockstep run publishes per topic (by construction of the nodes, from
    the port table): the recorder drains until it has them all; the runner then checks the
    publishers' own counts. A gyro_dropout's samples are not sent, and the nodes that apply faults
    say so on /diagnostics at each change (gimbal_common.faults)."""
    counts = ports.expected_counts(nodes, config.port_shape(), config.n_steps, config.dt_ns)
    faults = config.fault_list()
    dropped = dropped_samples(faults, config.n_steps, config.dt)
    if dropped and topics.GYRO in counts:
        counts[topics.GYRO] -= dropped
    events = diagnostics_events(faults, config.n_steps, config.dt)
    extra = sum(events.get(ports.role_of(node), 0) for node in nodes)
    if extra and topics.DIAGNOSTICS in counts:
        counts[topics.DIAGNOSTICS] += extra
    return counts


def graph_priority(mode: str, composed: bool) -> int:
    """The SCHED_FIFO priority a graph's nodes are given (0: the normal policy): a real-time
    composed graph's ``realtime_priority()``; one process per node and lockstep stay normal
    (``run_parameters`` says why)."""
    return realtime_priority() if mode == "realtime" and composed else 0


def run_parameters(
    config: RunConfig,
    mode: str,
    timeout: float,
    executor: str,
    recorded: bool,
    node_params: Mapping[str, Mapping[str, Any]] | None = None,
    composed: bool = False,
) -> dict[str, dict]:
    """Every node's parameters for one run of ``config`` in ``mode`` (the runner's and ``gimbal-ws
    up``'s): ``node_params`` (``config.node_parameters(mode)``; computed when not given) plus the
    runner's own: the start awaits, the stop left to the runner, the plant's input timeout and the
    executor. Realtime runs put every node but the plant on the plant's /clock (idle once it is
    done) and gate the plant's start on the graph being up; a ``composed`` one runs its process at
    SCHED_FIFO ``realtime_priority()``. One process per node stays at normal priority: several
    SCHED_FIFO processes that wait for each other on one CPU were seen to stop being scheduled
    (docs/realtime.md)."""
    priority = graph_priority(mode, composed)
    base = config.node_parameters(mode) if node_params is None else node_params
    params = {name: dict(p) for name, p in base.items()}
    for node, items in await_matched(config, list(params), recorded).items():
        params[node]["await_matched"] = items
    params["plant"]["await_ready"] = [name for name in params if name != "plant"]
    for node in params.values():  # the runner stops the nodes itself, in order (recorder first)
        node["exit_when_done"] = False
    params["plant"]["input_timeout"] = float(timeout)
    for name, p in params.items():
        p["executor"] = executor
        if mode == "realtime" and name != "plant":
            p["use_sim_time"] = True
        if mode == "realtime" and name == "plant":
            p["start_gate"] = True
        if priority:
            p["realtime_priority"] = priority
    return params
