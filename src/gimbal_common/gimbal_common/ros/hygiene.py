"""Input hygiene: a NaN, infinite or out-of-range input is refused, counted and logged; the last
good value is held. Nothing refused ever reaches the model (``InputGuard``). An input that stops
coming is noticed, counted and logged the same way in every node (``StalenessWatch``)."""

from __future__ import annotations

import math
import time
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


class StalenessWatch:
    """An input that must keep coming: fresh while its last accepted arrival is at most
    ``limit_periods`` control periods old (0: never stale). Realtime nodes time it on their steady
    clock (``arrived`` / ``fresh``: stamps by hand mix the plant's simulation time and the others'
    wall time); the lockstep controller passes the age in steps (``judge``). Each stale sample is
    counted (``stale_samples``, on /diagnostics), the first of a stretch logged (throttled) saying
    what the node does instead, and the return to fresh logged once."""

    def __init__(self, node: Node, what: str, limit_periods: int, dt_ns: int, instead: str) -> None:
        self.node = node
        self.what = what  # "gyro sample", "true LOS rate"
        self.limit_periods = limit_periods
        self.dt_ns = dt_ns
        self.instead = instead  # what the node does while stale
        self.received_ns: int | None = None  # steady clock of the last accepted arrival
        self.stale_samples = 0
        self.stale_now = False

    def arrived(self) -> None:
        """An accepted sample came (a refused one is no sample)."""
        self.received_ns = time.monotonic_ns()

    def fresh(self) -> bool:
        """Realtime: whether the last accepted sample arrived recently enough to use it (counts
        and logs a stale one). Before the first sample nothing is stale."""
        if self.limit_periods == 0 or self.received_ns is None:
            return True
        return self.judge(time.monotonic_ns() - self.received_ns)

    def judge(self, age_ns: int) -> bool:
        """Whether a sample age_ns old is fresh (counts and logs a stale one)."""
        fresh = self.limit_periods == 0 or age_ns <= self.limit_periods * self.dt_ns
        if not fresh:
            self.stale_samples += 1
            limit = f"limit {self.limit_periods} periods"
            self.node.get_logger().warn(
                f"{self.what} is {age_ns / 1e6:.1f} ms old ({limit}): {self.instead}",
                throttle_duration_sec=1.0,
            )
        elif self.stale_now:
            self.node.get_logger().info(f"{self.what} is fresh again")
        self.stale_now = not fresh
        return fresh
