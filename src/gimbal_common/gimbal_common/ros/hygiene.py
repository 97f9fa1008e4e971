"""Input hygiene: a NaN, infinite or out-of-range input is refused, counted and logged; the last
good value is held. Nothing refused ever reaches the model (``InputGuard``). An input that stops
coming is noticed, counted and logged the same way in every node (``StalenessWatch``, the plant's
watchdog), as lapses (``LapseLog``): counted on /diagnostics, a long one logged as it happens, brief
ones as one digest line a minute at most and one at the end, so a graph whose inputs keep coming
logs nothing between its start and stop lines."""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Sequence

from rclpy.node import Node

from gimbal_common.timebase import NS_PER_S
from gimbal_common.timeouts import input_stale

OUTAGE_NS = NS_PER_S  # a lapse this long is logged when it reaches it (and its end)
DIGEST_PERIOD_NS = 60 * NS_PER_S  # brief lapses: one digest line a minute at most, one at the end


class InputGuard:
    def __init__(self, node: Node) -> None:
        self.node = node
        self.refused: Counter[str] = Counter()

    def accept(self, topic: str, values: Sequence[float], limit: float | Sequence[float], what: str) -> bool:
        """True if every value is finite and |value| <= its limit (one for all, or one per value);
        otherwise count, log (throttled), refuse."""
        # ``v - v == 0.0``: v is finite (inf - inf and NaN - NaN are NaN); ``v > lim or -v > lim``:
        # |v| > lim; comparisons rather than calls: every input of every step passes here.
        if isinstance(limit, (int, float)):  # one limit for all: the common case, without a list
            for v in values:
                if v - v != 0.0 or v > limit or -v > limit:
                    self.refuse(topic, f"{what}: {v!r} is not finite or exceeds {limit:g}")
                    return False
            return True
        for v, lim in zip(values, limit, strict=True):
            if v - v != 0.0 or v > lim or -v > lim:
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


class LapseLog:
    """The log of one input's lapses (a stale stretch, a watchdog trip): ``begin`` one, tell its
    length so far with ``lasting``, ``end`` it. A lapse that reaches ``OUTAGE_NS`` (of the caller's
    time base) is logged then, and its end; the brief ones are counted and logged as a digest at
    most once per ``DIGEST_PERIOD_NS`` of the steady clock (a log's cadence, not an event of the
    run) and by ``close`` at the end."""

    def __init__(self, node: Node, what: str, instead: str) -> None:
        self.node = node
        self.what = what  # "gyro sample stale", "watchdog"
        self.instead = instead  # what the node does during a lapse
        self.brief = 0  # brief lapses since the last digest
        self.longest_ns = 0
        self.current_ns = 0
        self.outage = False  # the current lapse was logged as an outage
        self.active = False
        self.digest_from_ns = time.monotonic_ns()

    def begin(self) -> None:
        self.active, self.current_ns, self.outage = True, 0, False

    def lasting(self, length_ns: int, detail: str = "") -> None:
        """The current lapse has lasted ``length_ns``; ``detail`` names what lapsed."""
        self.current_ns = max(self.current_ns, length_ns)
        if not self.outage and length_ns >= OUTAGE_NS:
            self.outage = True
            on = f" ({detail})" if detail else ""
            self.node.get_logger().warn(
                f"{self.what}{on} for {length_ns / 1e6:.0f} ms: {self.instead} until it ends"
            )

    def end(self) -> None:
        if not self.active:
            return
        self.active = False
        if self.outage:
            self.node.get_logger().info(f"{self.what}: over after {self.current_ns / 1e6:.0f} ms")
        else:
            self.brief += 1
            self.longest_ns = max(self.longest_ns, self.current_ns)
        self._digest(final=False)

    def _digest(self, final: bool) -> None:
        now = time.monotonic_ns()
        if not self.brief or (not final and now - self.digest_from_ns < DIGEST_PERIOD_NS):
            return
        span = "before the end" if final else f"in the last {(now - self.digest_from_ns) / NS_PER_S:.0f} s"
        self.node.get_logger().warn(
            f"{self.what}: {self.brief} brief lapse{'s' * (self.brief != 1)} {span} (longest"
            f" {self.longest_ns / 1e6:.1f} ms): {self.instead} during each"
        )
        self.brief, self.longest_ns, self.digest_from_ns = 0, 0, now

    def close(self) -> None:
        """At the end of the node: the digest of the brief lapses not yet logged."""
        self.end()
        self._digest(final=True)


class StalenessWatch:
    """An input that must keep coming: fresh while its last accepted arrival is at most
    ``limit_periods`` control periods old (0: never stale), in simulation time. Realtime nodes pass
    the time base they run on to ``arrived`` / ``fresh``: the controller the stamp of the newest
    plant sample it has seen (the samples it answers arrive in order, so a controller catching up
    on a backlog does not take its own delay for a stale gyro), the gyro its node clock (the plant's
    /clock by default; the wall clock with ``use_sim_time:=false``, e.g. a gyro without a plant).
    Timed on the steady clock instead, a plant late by a few milliseconds (the graph's processes
    share the CPUs) would make every input look stale at its next tick; in simulation time a late
    plant ages nothing, while a dead or descheduled sender still ages its input by one period per
    plant tick. A plant catching up on late ticks sends its samples in a burst, far faster than
    a period each, before the gyro (on the plant's /clock) has had its turn: in plant samples alone
    the gyro then aged by the whole burst and the controller skipped samples of a gyro that was
    on time (docs/realtime.md). So a caller may also pass the steady clock (``steady_ns``): the
    age is then the smaller of the two, and an input is
    stale only when it is older than the limit both in simulation time and on the steady clock
    (a burst ages it in simulation time only, a late plant on the steady clock only, a silent
    sender in both). A pause of the caller's own longer than the limit (its process descheduled:
    no sample asked about) stopped the sender too, so the steady clock counts from its end. The
    lockstep controller passes the age in steps (``judge``). Each stale sample is counted
    (``stale_samples``, on /diagnostics); a stretch of stale samples is a lapse of ``LapseLog``
    (call ``close`` at the node's end)."""

    def __init__(self, node: Node, what: str, limit_periods: int, dt_ns: int, instead: str) -> None:
        self.node = node
        self.what = what  # "gyro sample", "true LOS rate"
        self.limit_periods = limit_periods
        self.dt_ns = dt_ns
        self.instead = instead  # what the node does while stale
        self.received_ns: int | None = None  # time (the caller's base) of the last accepted arrival
        self.received_steady_ns: int | None = None  # and the steady clock's, if the caller gave it
        self.asked_steady_ns: int | None = None  # the steady clock at the last ``fresh``
        self.resumed_steady_ns = 0  # ... and when asking resumed after a pause beyond the limit
        self.stale_samples = 0
        self.stale_now = False
        self.lapses = LapseLog(node, f"{what} stale", instead)

    def arrived(self, now_ns: int, steady_ns: int | None = None) -> None:
        """An accepted sample came at ``now_ns`` (and ``steady_ns`` of the steady clock); a refused
        one is no sample."""
        self.received_ns = now_ns
        self.received_steady_ns = steady_ns

    def fresh(self, now_ns: int, steady_ns: int | None = None) -> bool:
        """Realtime: whether the last accepted sample arrived recently enough at ``now_ns`` (and,
        given both, at ``steady_ns`` of the steady clock: a burst of samples ages nothing there)
        to use it (counts and logs a stale one). Before the first sample nothing is stale."""
        if self.limit_periods == 0 or self.received_ns is None:
            return True
        if now_ns < self.received_ns:  # time went back (a restarted plant): age from now on
            self.received_ns = now_ns
        age = now_ns - self.received_ns
        if steady_ns is not None and self.received_steady_ns is not None:
            pause = steady_ns - self.asked_steady_ns if self.asked_steady_ns is not None else 0
            if pause > self.limit_periods * self.dt_ns:
                self.resumed_steady_ns = steady_ns  # the caller was stalled: so was the sender
            self.asked_steady_ns = steady_ns
            age = min(age, steady_ns - max(self.received_steady_ns, self.resumed_steady_ns))
        return self.judge(age)

    def judge(self, age_ns: int) -> bool:
        """Whether a sample age_ns old is fresh (counts and logs a stale one)."""
        fresh = not input_stale(age_ns, self.limit_periods * self.dt_ns)
        if not fresh:
            self.stale_samples += 1
            if not self.stale_now:
                self.lapses.begin()
            self.lapses.lasting(age_ns, f"limit {self.limit_periods} periods")
        elif self.stale_now:
            self.lapses.end()
        self.stale_now = not fresh
        return fresh

    def close(self) -> None:
        self.lapses.close()
