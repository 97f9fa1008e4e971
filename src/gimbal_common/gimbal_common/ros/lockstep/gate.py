"""The plant's start gate: step 0 may go out only when every node in ``await_ready`` has announced
itself on the ready topic (``announce``: its name and the topics it reads), the plant's own
publishers have matched ``await_matched``, and every input topic has a publisher (and, with
``[auto]``, every announcer's publishers, by the counts it announced, have matched every announced
reader). ``[auto]`` (the default by hand) derives both from who announced
(docs/third_party_controller.md); the runner gives explicit lists. ``lacking()`` says what is
still missing, naming the executable that should provide it (from the port table);
``open_when_complete(start)`` polls on a steady clock, says every ``WAIT_REPORT_S`` what it waits
for (a graph started by hand shows what is missing) and fails the run after ``startup_timeout`` s:
the wait is bounded in both time modes."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from gimbal_common.ros import ports, qos, topics
from gimbal_common.ros.clocks import steady_clock
from gimbal_common.ros.lockstep.announce import unmatched
from gimbal_common.ros.lockstep.handshake import AUTO, parse_announcement
from gimbal_common.ros.lockstep.supervisor import fail_run

if TYPE_CHECKING:
    from gimbal_common.ros.node import GimbalNode

WAIT_REPORT_S = 2.0  # the start gate says what it waits for this often
# How often the gate looks: a composed graph is complete at the first look, which came 50 ms after
# the plant's start at the supervisor's period, each run's wait; a look (the graph's matches and
# publishers) costs tens of µs.
GATE_POLL_S = 0.005


def expected_publisher(topic: str) -> str:
    """The executable(s) that should publish ``topic`` (for errors naming the culprit)."""
    roles = ports.publishers_of(topic) if topic in ports.TOPICS else []
    return " or ".join(ports.NODES[role].executable for role in roles) or "its publisher"


class StartGate:
    def __init__(
        self,
        node: GimbalNode,
        await_matched: Sequence[str],
        await_ready: Sequence[str],
        inputs: Sequence[str],
        startup_timeout: float,
    ) -> None:
        from std_msgs.msg import String

        self.node = node
        self.await_matched = list(await_matched)
        self.await_ready = list(await_ready)
        self.inputs = list(inputs)
        self.startup_timeout = startup_timeout
        self.ready: dict[str, tuple[str, ...]] = {}  # announced node -> the topics it reads
        self.matched: dict[str, dict[str, int]] = {}  # announced node -> its publishers' matches
        self.since = time.monotonic()
        self.last_wait_report = self.since  # the first report after WAIT_REPORT_S
        self._timer = None
        node.create_subscription(String, topics.LOCKSTEP_READY, self._on_ready, qos.READY)

    def _on_ready(self, msg) -> None:
        announced = parse_announcement(msg.data)
        if announced is None:
            self.node.get_logger().warn(f"{topics.LOCKSTEP_READY}: ignored malformed {msg.data!r}")
            return
        name, reads, matched = announced
        self.ready[name] = reads
        if matched is not None:  # a later announcement of the same node replaces the earlier
            self.matched[name] = matched

    def lacking(self) -> list[str]:
        """What the graph still lacks before step 0 (empty: open). With ``[auto]`` (by hand):
        every node that publishes a topic this node or an announced node reads must have
        announced, and each of this node's publishers must have matched every announced reader of
        its topic and every subscription the graph shows (an unannounced reader, a recorder say,
        must not stand in for an announced one)."""
        mine = self.node.publishers_by_topic
        if self.await_matched == [AUTO]:
            need = ports.announced_readers(self.ready, mine)
            awaited = [f"{t}={max(n, self.node.count_subscribers(t))}" for t, n in need.items()]
            lacking = unmatched(self.node, awaited)
        else:
            lacking = unmatched(self.node, self.await_matched)
        read = list(self.inputs)  # what someone needs from step 0, this node's own topics aside
        if self.await_ready == [AUTO]:
            for subscribed in self.ready.values():
                read += [t for t in subscribed if t not in mine and t not in read]
            silent: dict[str, list[str]] = {}  # publishers that have not announced -> their topics
            for topic in read:
                for name in sorted({i.node_name for i in self.node.get_publishers_info_by_topic(topic)}):
                    if name != self.node.get_name() and name not in self.ready:
                        silent.setdefault(name, []).append(topic)
            lacking += [
                f"{name} not ready (publishes {', '.join(pub)}; has not announced on {topics.LOCKSTEP_READY})"
                for name, pub in silent.items()
            ]
            lacking += self._unmatched_announcers()
        else:
            lacking += [
                f"{name} not ready (not running, or its publishers not matched)"
                for name in self.await_ready
                if name not in self.ready
            ]
        for topic in read:
            if self.node.count_publishers(topic) == 0:
                lacking.append(f"{topic} has no publisher ({expected_publisher(topic)} missing)")
        return lacking

    def _unmatched_announcers(self) -> list[str]:
        """Announced nodes whose publishers (by the counts they announced) have not yet matched
        every reader: the plant for what it reads, and every other announced node."""
        lacking = []
        for name, counts in self.matched.items():
            need = ports.readers_to_match(self.ready, counts, name)
            for topic, have in counts.items():
                if have < need[topic]:
                    lacking.append(f"{name}'s {topic} matched {have}/{need[topic]} announced readers")
        return lacking

    def publishers_of(self, topic: str) -> str:
        """Who publishes ``topic`` now, or why nobody does."""
        names = sorted({i.node_name for i in self.node.get_publishers_info_by_topic(topic)})
        return ", ".join(names) if names else f"no publisher: {expected_publisher(topic)} is not running"

    def open_when_complete(self, start: Callable[[], None], fail_t_ns: Callable[[], int]) -> None:
        """Call ``start()`` once nothing is lacking; fail the run (stamped ``fail_t_ns()``) if the
        graph is still incomplete after ``startup_timeout`` s."""
        self.since = self.last_wait_report = time.monotonic()

        def poll() -> None:
            if self.node.stop_requested:
                self._timer.cancel()
                return
            lacking = self.lacking()
            if not lacking:
                self._timer.cancel()
                start()
            elif self._waited(lacking) > self.startup_timeout:
                self._timer.cancel()
                reason = f"graph incomplete after {self.startup_timeout:.1f} s: " + "; ".join(lacking)
                fail_run(self.node, reason, fail_t_ns())

        self._timer = self.node.create_timer(GATE_POLL_S, poll, clock=steady_clock())

    def _waited(self, lacking: list[str]) -> float:
        """Seconds spent waiting; every WAIT_REPORT_S says what for."""
        now = time.monotonic()
        if now - self.last_wait_report >= WAIT_REPORT_S:
            self.last_wait_report = now
            self.node.get_logger().info("waiting to start: " + "; ".join(lacking))
        return now - self.since
