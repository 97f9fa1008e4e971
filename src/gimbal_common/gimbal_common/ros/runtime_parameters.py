"""The runtime parameters of the graph's nodes: how a node runs (its time mode and rate, its waits,
its input limits, its executor), not the model it runs (``parameters.CoreParameters``).

Each is declared here once, with its default, its help and its one range check, and every node
that has it takes it from here (``declare_runtime``; ``declare_timing`` and ``declare_faults``
for the ones a node derives more from). A bad value stops the node before it starts with one
line, ``<node>: parameter <name> must be <expected>, got <value>`` (``NodeConfigError``, exit 2),
whether it came from ``-p`` or a parameter file. Types are dynamic (``1`` where ``1.0`` is meant is
accepted), so a value of the wrong type gets the same line.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from gimbal_common import faults, timeouts
from gimbal_common.deadlines import WAKE_MARGIN_US
from gimbal_common.ros import topics
from gimbal_common.ros.errors import NodeConfigError
from gimbal_common.ros.lockstep.handshake import AUTO
from gimbal_common.ros.parameters import plain
from gimbal_common.ros.process import EXECUTORS
from gimbal_common.timebase import NS_PER_S, period_ns, step_count

MODES = ("realtime", "lockstep")
TRIGGERS = ("sample", "timer")


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _positive(v: Any) -> bool:  # inf allowed: no limit
    return _number(v) and v > 0


def _finite_positive(v: Any) -> bool:
    return _number(v) and math.isfinite(v) and v > 0


def _finite_nonnegative(v: Any) -> bool:
    return _number(v) and math.isfinite(v) and v >= 0


def _integer(low: int, high: float = math.inf) -> Callable[[Any], bool]:
    return lambda v: isinstance(v, int) and not isinstance(v, bool) and low <= v <= high


def _flag(v: Any) -> bool:
    return isinstance(v, bool)


def _names(v: Any) -> bool:
    return isinstance(v, list) and all(isinstance(s, str) and s for s in v)


def _awaited_matches(v: Any) -> bool:
    """[auto], or '/topic=count' items (count: a whole number; '/topic' alone: 1)."""
    if not _names(v) or v == [AUTO]:
        return _names(v)
    for item in v:
        topic, _, count = item.partition("=")
        if not topic.startswith("/") or not (count == "" or count.isdigit()):
            return False
    return True


@dataclass(frozen=True)
class Runtime:
    """One runtime parameter: ``valid(value)`` is its range check, ``expected`` says it in words."""

    name: str
    default: Any
    help: str
    expected: str
    valid: Callable[[Any], bool]


RUNTIME = {
    p.name: p
    for p in (
        Runtime(
            "mode",
            "realtime",
            "realtime (the plant on a wall-clock timer, the others on its /clock) or lockstep (every"
            " node steps once the inputs of the step are in: the runner's mode)",
            "'realtime' or 'lockstep'",
            lambda v: v in MODES,
        ),
        Runtime(
            "control_rate",
            1000.0,
            "control rate, Hz: the plant's steps, the controller's, the base motion's samples",
            "a finite rate > 0 Hz",
            _finite_positive,
        ),
        Runtime(
            "sample_rate",
            1000.0,
            "gyro sample rate, Hz (the control rate in lockstep)",
            "a finite rate > 0 Hz",
            _finite_positive,
        ),
        Runtime(
            "duration",
            0.0,
            "simulated seconds to run (0 = until stopped)",
            "a time >= 0 s",
            _finite_nonnegative,
        ),
        Runtime(
            "exit_when_done",
            True,
            "with a duration: exit 0 once the run's last step is done (lockstep: every node; realtime:"
            " the plant, whose clock the others follow) (the runner sets false)",
            "true or false",
            _flag,
        ),
        Runtime(
            "executor",
            "events",
            "events or single_threaded",
            "'events' or 'single_threaded'",
            EXECUTORS.__contains__,
        ),
        Runtime(
            "await_matched",
            [AUTO],
            "'topic=count' matched subscriptions before the node starts (the plant's start gate) or"
            " announces itself ready (the others); [auto] = every announced reader",
            "[auto] or a list of '/topic=count'",
            _awaited_matches,
        ),
        Runtime(
            "await_ready",
            [AUTO],
            "start gate: nodes that must have announced; [auto] = every publisher of what the graph reads",
            "[auto] or a list of node names",
            _names,
        ),
        Runtime(
            "start_gate",
            False,  # the plant's default is its mode's (lockstep: true)
            "wait for await_ready/await_matched before step 0",
            "true or false",
            _flag,
        ),
        Runtime(
            "input_timeout",
            5.0,
            "lockstep: s to wait for a step's inputs",
            "a finite time > 0 s",
            _finite_positive,
        ),
        Runtime(
            "startup_timeout",
            30.0,
            "lockstep: s to wait for the graph",
            "a finite time > 0 s",
            _finite_positive,
        ),
        Runtime(
            "faults",
            "",
            "JSON fault list (a scenario's faults:); empty = none",
            "a JSON fault list",
            lambda v: isinstance(v, str),  # its content: gimbal_common.faults.loads
        ),
        Runtime(
            "seed",
            0,
            "noise seed: the same seed repeats the same noise",
            "an integer >= 0",
            _integer(0),
        ),
        Runtime(
            "max_input_rate",
            100.0,
            "refuse |rate| inputs above this, rad/s",
            "a limit > 0 rad/s",
            _positive,
        ),
        Runtime(
            "max_input_angle",
            2 * math.pi,
            "refuse |angle| inputs above this, rad",
            "a limit > 0 rad",
            _positive,
        ),
        Runtime(
            "max_input_voltage",
            100.0,
            "refuse |voltage| above this, V",
            "a limit > 0 V",
            _positive,
        ),
        Runtime(
            "max_base_rate",
            50.0,
            "refuse |base rate| above this, rad/s",
            "a limit > 0 rad/s",
            _positive,
        ),
        Runtime(
            "max_base_accel",
            1.0e6,
            "refuse |base accel| above this",
            "a limit > 0",
            _positive,
        ),
        Runtime(
            "voltage_joints",
            list(topics.JOINTS),
            "joints whose voltage each step waits for",
            f"a list of joints out of {', '.join(topics.JOINTS)}",
            lambda v: isinstance(v, list) and all(j in topics.JOINTS for j in v),
        ),
        Runtime(
            "watchdog_periods",
            0,
            "periods without an accepted voltage -> 0 V; 0 = the mode's default (lockstep"
            f" {timeouts.WATCHDOG_PERIODS}, realtime {timeouts.REALTIME_WATCHDOG_S:g} s of periods)",
            "an integer >= 0 (0: the mode's default)",
            _integer(0),
        ),
        Runtime(
            "realtime_priority",
            0,
            "realtime: SCHED_FIFO priority 1..99 for this node's process (bounded:"
            " gimbal_common.ros.scheduling); 0 = normal",
            "an integer 0..99",
            _integer(0, 99),
        ),
        Runtime(
            "wake_margin_us",
            WAKE_MARGIN_US,
            "realtime: wake each steady-clock tick this early and wait the rest to its deadline"
            " (gimbal_common.deadlines); 0 = wake on the deadline",
            "an integer 0..period in µs",
            _integer(0, 1_000_000),
        ),
        Runtime(
            "rate_timeout_periods",
            20,
            "realtime: publish nothing once no true rate arrived for this many periods; 0 = off",
            "an integer >= 0 (0: off)",
            _integer(0),
        ),
        Runtime(
            "gyro_timeout_periods",
            timeouts.GYRO_TIMEOUT_PERIODS,
            "skip samples once no gyro sample arrived for this many periods (lockstep: steps); 0 = off",
            "an integer >= 0 (0: off)",
            _integer(0),
        ),
        Runtime(
            "trigger",
            "sample",
            "realtime: 'sample' (answer each plant sample) or 'timer' (own clock)",
            "'sample' or 'timer'",
            TRIGGERS.__contains__,
        ),
        Runtime(
            "lookahead_steps",
            10,
            "lockstep: publish the base motion and commands this many steps ahead of /clock",
            "an integer >= 1",
            _integer(1),
        ),
    )
}


def declare_runtime(node: Node, name: str, default: Any = None) -> Any:
    """Declare runtime parameter ``name`` (``RUNTIME``) on ``node`` and return its checked value (a
    whole number where a float is meant as that float); ``default`` replaces the table's where a
    node's depends on how it runs (the plant's start gate)."""
    spec = RUNTIME[name]
    default = spec.default if default is None else default
    descriptor = ParameterDescriptor(description=spec.help, dynamic_typing=True)
    node.declare_parameter(name, default, descriptor)
    value = plain(node.get_parameter(name).value)
    if isinstance(default, float) and _number(value):
        value = float(value)
    if not spec.valid(value):
        raise NodeConfigError(f"{node.get_name()}: parameter {name} must be {spec.expected}, got {value!r}")
    return value


def declare_timing(node: Node, rate_name: str = "control_rate") -> tuple[str, int, float, int]:
    """What every node of the graph declares: ``mode``, its rate (``rate_name``), ``duration`` and
    ``exit_when_done`` (set on the node: GimbalNode.run_done). Returns (mode, period in ns, period
    in s, number of steps; 0 = unbounded)."""
    mode = declare_runtime(node, "mode")
    dt_ns = period_ns(declare_runtime(node, rate_name))
    duration = declare_runtime(node, "duration")
    n_steps = step_count(duration, dt_ns / NS_PER_S) if duration > 0 else 0
    node.exit_when_done = declare_runtime(node, "exit_when_done") and n_steps > 0
    return mode, dt_ns, dt_ns / NS_PER_S, n_steps


def declare_faults(node: Node, role: str) -> list:
    """The ``faults`` parameter of the nodes that apply faults (``role``: plant, gyro, controller,
    gimbal_common.faults.APPLIED_BY): the JSON fault list the runner passes from a scenario's
    ``faults:``; "" = none. Also sets the node's ``faults`` and ``fault_role``
    (GimbalNode.fault_row_at, fault_status)."""
    text = declare_runtime(node, "faults")
    try:
        node.faults = faults.loads(text)
    except ValueError as exc:
        raise NodeConfigError(f"{node.get_name()}: parameter faults: {exc}") from None
    node.fault_role = role
    return node.faults
