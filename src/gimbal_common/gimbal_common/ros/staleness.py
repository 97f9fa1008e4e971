"""Whether a realtime input is recent enough to act on, in simulation time.

The controller's gyro timeout and the gyro's true-rate timeout are both "no accepted sample for N
periods". Both used to measure the age on the steady clock. But a realtime graph's four processes
share the CPUs, and a plant that was late by a few milliseconds made every input look stale at its
next tick (the gyro and the controller can only answer a tick after it): the controller skipped
samples and the plant's watchdog engaged and released, every few hundred milliseconds on a quiet
machine. In simulation time a late plant ages nothing, while a dead or descheduled sender still
ages its input by one period per plant tick.

Each node passes the time base it runs on (``now_ns``): the controller the stamp of the newest
plant sample it has seen (the samples it answers arrive in order, so a controller catching up on a
backlog does not mistake its own delay for a stale gyro, as the /clock, which jumps to the newest
tick at once, would make it), the gyro its node clock (the plant's /clock by default; the wall
clock with ``use_sim_time:=false``, e.g. a gyro without a plant).
"""

from __future__ import annotations

from rclpy.node import Node


class Freshness:
    """Age of the last accepted sample against ``limit_periods`` periods of ``period_ns`` (0 = never
    stale), on the caller's time base. ``stale_samples`` counts the checks that found it stale."""

    def __init__(self, node: Node, limit_periods: int, period_ns: int, what: str, consequence: str) -> None:
        self.node = node
        self.limit_ns = limit_periods * period_ns
        self.limit_periods = limit_periods
        self.what = what
        self.consequence = consequence
        self.received_ns: int | None = None  # time of the last accepted sample
        self.stale_samples = 0
        self.stale_now = False

    def received(self, now_ns: int) -> None:
        """An accepted sample came in at ``now_ns``."""
        self.received_ns = now_ns

    def fresh(self, now_ns: int) -> bool:
        """Whether the last accepted sample is recent enough at ``now_ns`` (True before the first
        one). Logs each change, at most once a second each way."""
        if self.limit_ns == 0 or self.received_ns is None:
            return True
        if now_ns < self.received_ns:  # time went back (a restarted plant): age from now on
            self.received_ns = now_ns
        age_ns = now_ns - self.received_ns
        fresh = age_ns <= self.limit_ns
        logger = self.node.get_logger()
        if not fresh:
            self.stale_samples += 1
            if not self.stale_now:
                logger.warn(
                    f"{self.what} is {age_ns / 1e6:.1f} ms old (limit {self.limit_periods} periods):"
                    f" {self.consequence}",
                    throttle_duration_sec=1.0,
                )
        elif self.stale_now:
            logger.info(f"{self.what} is fresh again", throttle_duration_sec=1.0)
        self.stale_now = not fresh
        return fresh
