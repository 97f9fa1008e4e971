"""Input hygiene: a NaN, infinite or out-of-range input is refused, counted and logged; the last
good value is held. Nothing refused ever reaches the model."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence

from rclpy.node import Node


class InputGuard:
    def __init__(self, node: Node) -> None:
        self.node = node
        self.refused: Counter[str] = Counter()

    def accept(self, topic: str, values: Sequence[float], limit: float | Sequence[float], what: str) -> bool:
        """True if every value is finite and |value| <= its limit (one for all, or one per value);
        otherwise count, log (throttled), refuse."""
        limits = [limit] * len(values) if isinstance(limit, (int, float)) else limit
        for v, lim in zip(values, limits, strict=True):
            if not math.isfinite(v) or abs(v) > lim:
                self.refuse(topic, f"{what}: {v!r} is not finite or exceeds {lim:g}")
                return False
        return True

    def refuse(self, topic: str, reason: str) -> None:
        """Count and log (throttled) one refused message of ``topic``."""
        self.refused[topic] += 1
        self.node.get_logger().warn(
            f"refused a message on {topic}: {reason}; holding the last good value",
            throttle_duration_sec=1.0,
        )

    def summary(self) -> dict[str, int]:
        return {f"refused {topic}": n for topic, n in sorted(self.refused.items())}

    @property
    def total(self) -> int:
        return sum(self.refused.values())
