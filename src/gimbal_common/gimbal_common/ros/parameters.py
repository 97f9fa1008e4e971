"""Core parameter dataclasses exposed as ROS 2 parameters.

A core params class maps to flat dotted names (``X.to_flat()`` / ``X.from_flat(d)``); each name is
declared as a ROS parameter (YAML parameter files set them with ``--params-file``). Changes at run
time go through ``from_flat`` first: a value the core refuses is refused with its reason, and nothing
changes. Types are dynamic so ``1`` in a YAML file is accepted where ``1.0`` is meant.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Generic, TypeVar

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from gimbal_common.ros.lockstep import period_ns
from gimbal_common.ros.runtime import NodeConfigError
from gimbal_common.timebase import step_count

T = TypeVar("T")


def _plain(value: Any) -> Any:
    if isinstance(value, (list, tuple)) or type(value).__name__ == "array":
        return [float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v for v in value]
    return value


class CoreParameters(Generic[T]):
    """Declares ``defaults`` under ``prefix`` and keeps the validated core object in ``value``.

    ``rename`` maps a core key to another ROS name where the core's name would clash with a node
    parameter (the controller's ``mode`` is the node's ``loop_mode``: ``mode`` is realtime/lockstep).
    """

    def __init__(
        self,
        node: Node,
        prefix: str,
        defaults: dict[str, Any],
        build: Callable[[dict[str, Any]], T],
        on_change: Callable[[T, set[str]], str | None] | None = None,
        read_only: bool = False,
        rename: dict[str, str] | None = None,
    ) -> None:
        self.node = node
        self.prefix = prefix
        self.build = build
        self.on_change = on_change
        self.read_only = read_only
        self.names = {}
        rename = rename or {}
        declarations = []
        for key, default in defaults.items():
            ros_key = rename.get(key, key)
            full = f"{prefix}.{ros_key}" if prefix else ros_key
            self.names[full] = key
            descriptor = ParameterDescriptor(
                dynamic_typing=True, read_only=read_only
            )  # one each: rclpy fills it
            declarations.append((full, default, descriptor))
        # One call for all: one atomic set and one /parameter_events message, not one per name
        # (the plant's ~40 core parameters were a measurable share of its construction).
        node.declare_parameters("", declarations)
        self.flat = {key: _plain(node.get_parameter(full).value) for full, key in self.names.items()}
        try:
            self.value: T = build(dict(self.flat))
        except ValueError as exc:
            where = f"parameters {prefix}.*" if prefix else "parameters"
            raise NodeConfigError(f"{node.get_name()}: {where}: {exc}") from exc
        node.add_on_set_parameters_callback(self._on_set)

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        mine = [p for p in params if p.name in self.names]
        if not mine:
            return SetParametersResult(successful=True)
        candidate = dict(self.flat)
        for p in mine:
            candidate[self.names[p.name]] = _plain(p.value)
        try:
            value = self.build(dict(candidate))
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        changed = {self.names[p.name] for p in mine}
        if self.on_change is not None:
            refusal = self.on_change(value, changed)
            if refusal:
                return SetParametersResult(successful=False, reason=refusal)
        self.flat, self.value = candidate, value
        return SetParametersResult(successful=True)


def declare(node: Node, name: str, default: Any, description: str, read_only: bool = False) -> Any:
    """Declare one plain node parameter and return its value."""
    node.declare_parameter(name, default, ParameterDescriptor(description=description, read_only=read_only))
    return _plain(node.get_parameter(name).value)


def declare_timing(
    node: Node,
    mode_help: str,
    rate_name: str = "control_rate",
    rate_help: str = "control rate, Hz",
    with_duration: bool = True,
) -> tuple[str, int, float, int]:
    """The parameters every node of the graph shares: ``mode`` (realtime | lockstep), its rate and,
    for bounded runs, ``duration``. Returns (mode, period in ns, period in s, number of steps; 0 =
    unbounded). Bad values stop the node with one line naming the parameter."""
    name = node.get_name()
    mode = declare(node, "mode", "realtime", mode_help)
    if mode not in ("realtime", "lockstep"):
        raise NodeConfigError(f"{name}: parameter mode must be 'realtime' or 'lockstep', got {mode!r}")
    rate = declare(node, rate_name, 1000.0, rate_help)
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        raise NodeConfigError(f"{name}: parameter {rate_name} must be a finite rate > 0 Hz, got {rate!r}")
    dt_ns = period_ns(rate)
    n_steps = 0
    if with_duration:
        duration = declare(node, "duration", 0.0, "simulated seconds to run (0 = until stopped)")
        if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration >= 0):
            raise NodeConfigError(f"{name}: parameter duration must be a time >= 0 s, got {duration!r}")
        n_steps = step_count(duration, dt_ns / 1e9) if duration > 0 else 0
        exit_when_done = declare(
            node,
            "exit_when_done",
            True,
            "with a duration: exit 0 once the run's last step is done (lockstep: every node; realtime:"
            " the plant, whose clock the others follow) (the runner sets false)",
        )
        node.exit_when_done = bool(exit_when_done) and n_steps > 0
    return mode, dt_ns, dt_ns / 1e9, n_steps


def declare_faults(node: Node, role: str) -> list:
    """The ``faults`` parameter of the nodes that apply faults (``role``: plant, gyro, controller,
    gimbal_common.faults.APPLIED_BY): the JSON fault list the runner passes from a scenario's
    ``faults:``; "" = none. A malformed list stops the node with one line. Also sets the node's
    ``faults`` and ``fault_role`` (GimbalNode.fault_row_at, fault_status)."""
    from gimbal_common import faults

    text = declare(node, "faults", "", "JSON fault list (a scenario's faults:); empty = none")
    try:
        node.faults = faults.loads(text)
    except ValueError as exc:
        raise NodeConfigError(f"{node.get_name()}: parameter faults: {exc}") from None
    node.fault_role = role
    return node.faults
