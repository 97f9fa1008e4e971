"""A test node that listens to the graph (the ``probe`` fixture of tests/conftest.py): the LOS
rates and /diagnostics it heard, and the values of one node's /diagnostics by key."""

from __future__ import annotations

import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped
from rclpy.qos import QoSProfile, ReliabilityPolicy


class Probe:
    """A test node that listens to the graph."""

    def __init__(self, name: str) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.rates: list[tuple[float, float]] = []
        self.diags: list[DiagnosticArray] = []
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(
            Vector3Stamped, "/gimbal/los_rate", lambda m: self.rates.append((m.vector.y, m.vector.z)), qos
        )
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diags.append, qos)

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def node_names(self) -> set[str]:
        return set(self.node.get_node_names())

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)

    def diag_values(self, node: str, key: str) -> list[str]:
        """The values of ``key`` in the /diagnostics of ``node`` (the status name ends with it,
        e.g. "plant" for "gimbal_sim: plant") heard so far, oldest first."""
        return [
            kv.value
            for d in self.diags
            for s in d.status
            if s.name.endswith(node)
            for kv in s.values
            if kv.key == key
        ]

    def most(self, node: str, key: str) -> int:
        """The largest integer value of ``key`` in ``node``'s /diagnostics so far (a count); 0 before any."""
        return max((int(v) for v in self.diag_values(node, key)), default=0)

    def last_count(self, node: str, key: str) -> int | None:
        """The latest integer value of ``key`` in ``node``'s /diagnostics; None before any."""
        values = self.diag_values(node, key)
        return int(values[-1]) if values else None
