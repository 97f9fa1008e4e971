"""Real-time ticks on absolute deadlines, and how late they came. Plain Python: no rclpy.

A real-time node's tick j is due at ``start + j * period`` of its clock (the plant: the steady
clock; the nodes on the plant's /clock: simulation time), never at "a period after the last tick":
then a late tick does not push every later one back, and a run of n ticks takes n periods. rcl's
timers keep that grid but skip the periods they missed (a tick late by more than a period fires
once, and the missed ticks never come), so a bounded run of n ticks took longer than n periods
(10.20-10.29 s for 10 s at 1 kHz on a quiet 2-core machine) and the nodes on /clock sent fewer
samples than periods passed. ``Deadlines.due`` says how many ticks are due at a time, so a node
catches up on every one it missed (counting each tick late by more than a period as an overrun),
and ``Durations`` keeps how late each was (p50/p99/max, bounded memory).

Waking on time: a timer's wake-up is late by more than a busy wait (on a VM, at SCHED_FIFO, by
tens to hundreds of µs: bench/README.md) before the executor adds its own dispatch. A tick woken
``margin`` early (``Deadlines.early``) waits the rest itself on the steady clock (``wait_until``:
a busy wait), bounded by its deadline; its lateness stays its start minus its deadline.
"""

from __future__ import annotations

import time
from bisect import bisect_left, insort
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from itertools import accumulate

NS_PER_US = 1000
CATCH_UP_MAX = 100  # ticks one callback of a node on the plant's clock catches up on
WAKE_MARGIN_US = 150  # a steady-clock tick woken this early waits the rest (docs/realtime.md)
QUANTILES = (("p50", 0.5), ("p99", 0.99))


@dataclass
class Deadlines:
    """Tick j of a clock that started at ``start_ns`` is due at ``start_ns + j * period_ns``."""

    start_ns: int
    period_ns: int

    def deadline(self, j: int) -> int:
        return self.start_ns + j * self.period_ns

    def due(self, now_ns: int) -> int:
        """How many ticks after tick 0 are due at ``now_ns``: tick j is due once its deadline passed."""
        return max(0, (now_ns - self.start_ns) // self.period_ns)

    def start_of(self, j: int, now_ns: int, margin_ns: int) -> int | None:
        """When tick j starts, the ticks before it done at ``now_ns``: at once if its deadline has
        passed, at its deadline if that is at most ``margin_ns`` away (a tick woken early waits),
        else None (it waits for a later wake-up). A wake-up late by more than a period less the
        margin finds its own tick overdue and the next one's deadline close: both are done, the
        next at its deadline; rcl's timer wakes on the ticks' own grid and skips the periods it
        missed, so a wake-up that did only the overdue tick put every later tick a period late
        (each wake-up then found only the previous tick due)."""
        deadline = self.deadline(j)
        if deadline <= now_ns:
            return now_ns
        return deadline if deadline - now_ns <= margin_ns else None

    @classmethod
    def early(cls, first_wake_ns: int, period_ns: int, margin_ns: int) -> Deadlines:
        """The deadlines of a periodic timer whose first wake-up is at ``first_wake_ns``, each
        ``margin_ns`` after its wake-up (0: on it)."""
        return cls(first_wake_ns - period_ns + margin_ns, period_ns)

    @classmethod
    def following(cls, first_tick_ns: int, period_ns: int) -> Deadlines:
        """The deadlines of a node on the plant's /clock, whose step j is at j periods: the plant's
        steps when the node's first tick comes within CATCH_UP_MAX periods of the clock's start
        (the runner's runs: every node is up before the plant starts, and its first tick comes a
        few periods in), so it sends every step's sample from step 0; else (started by hand
        against a running plant, or on the wall clock) the grid of its first tick."""
        return cls(0 if first_tick_ns < CATCH_UP_MAX * period_ns else first_tick_ns, period_ns)


def wait_until(deadline_ns: int, now_ns: int, clock: Callable[[], int] = time.monotonic_ns) -> int:
    """The time ``deadline_ns`` of ``clock`` has passed, busy-waited from ``now_ns`` (at once if it
    has): the rest of a tick woken early, at most its margin. A sleep would wake as late as the timer."""
    while now_ns < deadline_ns:
        now_ns = clock()
    return now_ns


@dataclass
class Durations:
    """Durations counted in whole µs (so memory is bounded however long the run): p50, p99, max."""

    counts: Counter[int] = field(default_factory=Counter)
    n: int = 0
    max_ns: int = 0
    buckets: list[int] = field(default_factory=list)  # the keys of ``counts``, sorted as they come

    def add(self, ns: int) -> None:
        ns = max(0, ns)
        bucket = ns // NS_PER_US
        if bucket not in self.counts:  # rare once the run is going: the quantiles need no sort
            insort(self.buckets, bucket)
        self.counts[bucket] += 1
        self.n += 1
        self.max_ns = max(self.max_ns, ns)

    def quantile_us(self, q: float) -> float:
        """The q-quantile, µs (the µs bucket it falls in); 0.0 when empty."""
        return self.quantiles_us((q,))[0]

    def quantiles_us(self, qs: tuple[float, ...]) -> list[float]:
        """The ``qs``-quantiles, µs, from the buckets kept sorted and C-level passes (a realtime
        plant's /diagnostics reads them once a second, after a tick: ~1000 buckets)."""
        if not self.n:
            return [0.0] * len(qs)
        buckets = self.buckets
        seen = list(accumulate(map(self.counts.__getitem__, buckets)))
        return [float(buckets[min(bisect_left(seen, q * self.n), len(buckets) - 1)]) for q in qs]

    def summary_us(self) -> dict[str, float]:
        """{"p50", "p99", "max"} in µs; {} when nothing was counted."""
        if not self.n:
            return {}
        names, qs = zip(*QUANTILES, strict=True)
        out = dict(zip(names, self.quantiles_us(qs), strict=True))
        out["max"] = self.max_ns / NS_PER_US
        return out
