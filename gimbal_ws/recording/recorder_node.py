"""The recorder node: every topic of the graph, as the serialized CDR received, into one run bag.

Topics are discovered by polling the graph (``get_topic_names_and_types``), not listed; the
runner also names the graph's own topics of the run (``--graph-topic``), which are subscribed at
start so that publishers match the recorder without waiting for it to discover them. Each is
registered in the bag with what its publishers offer when discovery shows them, and subscribed
with ``raw=True`` (no deserialization, no re-encoding) and this QoS, on purpose:
reliable (best effort only if a publisher offers only that, as a reliable reader would not match
it), volatile (matches every publisher), KEEP_ALL history, so in lockstep nothing the DDS layer
delivered is dropped by the reader. Log and publish time = the header stamp (simulation time) of
messages whose first field is a ``std_msgs/Header`` (or ``builtin_interfaces/Time``: ``/clock``),
else the node's clock. SIGINT/SIGTERM close the bag (summary, index, metadata.yaml) and exit 0,
after a bounded drain of what is in flight (a second signal cuts it short); started by the runner,
it stops the same way when the runner dies (``gimbal_common.ros.lifeline``).

Run: ``python -m gimbal_ws.recording.recorder_node --out DIR [--meta run.loop=cascade] ...``;
once drained it reports its per-topic counts (``gimbal_common.protocol.Recorded``: it takes
nothing more, the runner may stop the publishers), then closes the bag. Or compose
``RecorderNode`` in a process of your own and call ``close()``.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import rclpy
from gimbal_common.ros import ports, scheduling
from gimbal_common.ros.process import STOP_POLL_S, StopFlag, exit_process, spin_while
from gimbal_common.ros.typesupport import skip_generator
from gimbal_common.ros.wire import stamp_ns
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from gimbal_common import protocol
from gimbal_ws.common.process import INTERRUPT_GRACE_S, STOP_GRACE_S
from gimbal_ws.recording import msgdefs
from gimbal_ws.recording.qos import Qos, completed, offered
from gimbal_ws.recording.writer import RunWriter
from gimbal_ws.recording.writer_process import ProcessWriter

# ROS's own topics, and the graph's unrecorded ones (the lockstep start handshake: not data).
DEFAULT_EXCLUDE = ("/rosout", "/parameter_events", *ports.unrecorded())
DRAIN_S = 0.2  # quiet at stop without expected counts (a stopped graph's last messages come in ms)
SETTLE_S = 0.1  # then this long on a wait-set executor
# A drain ends early enough that the bag is closed within the grace the runner gives the recorder
# before its SIGKILL (a killed recorder leaves an MCAP without its summary). Measured with 16 busy
# processes on 2 cores: 0.35 s from the signal to a closed bag (the quiet drain, then a close of
# 0.01-0.05 s); the margin is for a loaded machine's scheduling.
CLOSE_MARGIN_S = 2.0
DRAIN_MAX_S = STOP_GRACE_S - CLOSE_MARGIN_S  # a completed run's drain until its expected counts
UNEXPECTED_DRAIN_MAX_S = INTERRUPT_GRACE_S - CLOSE_MARGIN_S  # an interrupted or failed run's
ORPHAN_DRAIN_MAX_S = 1.0  # the runner is dead: finalize within its 2 s


class RecorderNode(Node):
    """Subscribes to every topic it discovers and writes it to ``RunWriter(out, metadata)``."""

    def __init__(
        self,
        out: Path,
        metadata: Mapping[str, Mapping[str, str]] | None = None,
        *,
        node_name: str = "gimbal_recorder",
        poll_period_s: float = 0.1,
        exclude: Iterable[str] = DEFAULT_EXCLUDE,
        include: Iterable[str] | None = None,
        derive_tf: bool = True,
        graph_topics: Iterable[str] = (),
        local_topics: Mapping[str, int] | None = None,
        arrivals: bool = False,
        own_process: bool = False,
        **node_kwargs,
    ) -> None:
        skip_generator()  # type support without the message code generator (0.2 s of CPU)
        super().__init__(node_name, **node_kwargs)
        # ``own_process``: the bag written by a child process (a real-time composed graph: no
        # chunk work in the graph's thread; gimbal_ws.recording.writer_process)
        make_writer = ProcessWriter if own_process else RunWriter
        self.writer = make_writer(Path(out), metadata, derive_tf=derive_tf)
        # Derived topics (/tf, /tf_static, /robot_description) are written by the writer from the
        # joint states; a DDS copy of them (e.g. a robot_state_publisher's) is not recorded twice.
        self._exclude = set(exclude) | (set(ports.DERIVED) if derive_tf else set())
        self._include = None if include is None else set(include)
        self._stamped: dict[str, bool] = {}
        # A stamped topic's writer sink once registered (``RunWriter.stamped_sink``: one append a
        # message, its stamp and its /tf made with the batch), as the composed graph hands them
        # over: the per-message write (a stamp read, checks, /tf derived message by message) was
        # most of this node's Python a step of the per-node graph (bench/README.md).
        self._sinks: dict[str, Callable[[bytes], None]] = {}
        self._types: dict[str, str] = {}
        self._subs: dict[str, object] = {}
        # ``arrivals``: each DDS-delivered topic's latest receive time (rmw's received_timestamp,
        # system clock, ns), for a stop that takes what had arrived before it (``drain_arrived``);
        # off for the runner's recorder (the callback's message info costs per message).
        self._arrivals = arrivals
        self.last_received_ns: dict[str, int] = {}
        # The graph's own topics of this run, subscribed before anyone publishes them: a publisher
        # then matches this reader as soon as DDS discovery pairs the two processes, not after this
        # node has seen the topic in its graph cache and subscribed (bench/: that second round made
        # the last node of a multi-process graph wait 1.5-2.4 s for its publishers to match).
        for topic in graph_topics:
            if topic not in self._exclude and (self._include is None or topic in self._include):
                self._subscribe(
                    topic, ports.RECORDED[topic], reliable=offered(topic).reliability == "reliable"
                )
        # The graph's own topics published by nodes of this process (composed: topic -> number of
        # publishers), handed over by them (``record_local``) rather than delivered by DDS: no
        # subscription, so discovery skips them (they are registered).
        self.local_topics: set[str] = set()
        for topic, n_publishers in (local_topics or {}).items():
            wanted = self._include is None or topic in self._include
            if wanted and topic in ports.RECORDED and topic not in self._exclude | set(self._subs):
                self._register_local(topic, n_publishers)
        self._timer = self.create_timer(poll_period_s, self._on_timer)
        self.poll_topics()

    @property
    def subscribed(self) -> set[str]:
        return set(self._subs)

    def counts(self) -> dict[str, int]:
        return self.writer.counts()

    def poll_topics(self) -> None:
        """Subscribe to every topic with a publisher that is not subscribed yet, and register each
        in the bag with what its publishers offer."""
        if self.writer.closed:
            return
        for topic, types in self.get_topic_names_and_types():
            if self.writer.has_topic(topic) or topic in self._exclude or not types:
                continue
            if self._include is not None and topic not in self._include:
                continue
            pubs = self.get_publishers_info_by_topic(topic)
            if not pubs:
                continue
            type_name = types[0]
            if len(types) > 1:
                self.get_logger().warning(f"{topic} has several types {types}; recording {type_name}")
            profiles = self._offered(topic, pubs)
            # Best effort only when a publisher really offers only that (a QoS not yet fully
            # discovered may read as unknown; a reliable reader still matches reliable writers).
            reliable = not any(q.reliability == "best_effort" for q in profiles)
            if topic not in self._subs and not self._subscribe(topic, type_name, reliable):
                continue
            self.writer.add_topic(topic, type_name, profiles)

    @staticmethod
    def _offered(topic: str, pubs) -> list[Qos]:
        """What ``pubs`` offer; discovery does not carry history/depth: the graph's own topics get
        their publishers'. No publisher discovered yet (a message came first): the graph's own."""
        if not pubs and topic in ports.RECORDED:
            return [offered(topic)]
        return [completed(Qos.from_rclpy(p.qos_profile), topic, topic in ports.RECORDED) for p in pubs]

    def _subscribe(self, topic: str, type_name: str, reliable: bool) -> bool:
        """A raw subscription of ``topic`` (False: its type has no definition; not recorded)."""
        try:
            self._stamped[topic] = msgdefs.first_field_is_stamp(type_name)
        except msgdefs.DefinitionNotFound as exc:
            self.get_logger().error(f"not recording {topic}: {exc}")
            self._exclude.add(topic)
            return False
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_ALL,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.VOLATILE,
        )
        self._types[topic] = type_name
        if self._arrivals:

            def callback(raw: bytes, info: dict, topic: str = topic) -> None:
                self.last_received_ns[topic] = info["received_timestamp"]
                self._on_message(topic, raw)
        else:
            sinks = self._sinks

            def callback(raw: bytes, topic: str = topic) -> None:  # type: ignore[misc]
                sink = sinks.get(topic)
                if sink is None:
                    self._on_message(topic, raw)
                else:
                    sink(raw)

        self._subs[topic] = self.create_subscription(_import_type(type_name), topic, callback, qos, raw=True)
        return True

    def _register_local(self, topic: str, n_publishers: int) -> None:
        type_name = ports.RECORDED[topic]
        self._stamped[topic] = msgdefs.first_field_is_stamp(type_name)
        self._types[topic] = type_name
        # one profile per publisher, as discovery lists them
        self.writer.add_topic(topic, type_name, [offered(topic)] * max(n_publishers, 1))
        self.local_topics.add(topic)

    def local_sink(self, topic: str) -> Callable[[bytes], None]:
        """``record_local`` of one topic of ``local_topics`` as one call per message: the writer's
        ``stamped_sink`` for a topic whose first field is a stamp (every one of the graph's)."""
        if self._stamped[topic]:
            return self.writer.stamped_sink(topic)
        return lambda raw: self.record_local(topic, raw)

    def record_local(self, topic: str, raw: bytes) -> None:
        """A message of ``topic`` (one of ``local_topics``) that a node of this process published:
        written as if DDS had delivered it (the same CDR bytes, stamped the same)."""
        if not self.writer.closed:  # (_write inlined: once per message of a composed graph)
            t = stamp_ns(raw) if self._stamped[topic] else self.get_clock().now().nanoseconds
            self.writer.write(topic, raw, t, t)

    def _on_message(self, topic: str, raw: bytes) -> None:
        if self.writer.closed:
            return
        if not self.writer.has_topic(topic):  # subscribed ahead; its first message came before the poll
            self.writer.add_topic(
                topic, self._types[topic], self._offered(topic, self.get_publishers_info_by_topic(topic))
            )
        self._write(topic, raw)
        if self._stamped[topic]:  # from the next message on (``arrivals`` keeps this path)
            self._sinks[topic] = self.writer.stamped_sink(topic)

    def _write(self, topic: str, raw: bytes) -> None:
        """One message into the bag, logged at its header stamp (its receive time if it has none)."""
        t = stamp_ns(raw) if self._stamped[topic] else self.get_clock().now().nanoseconds
        self.writer.write(topic, raw, t, t)

    def _on_timer(self) -> None:
        self.poll_topics()
        if not self.writer.closed:
            self.writer.maybe_flush()

    def close(self) -> dict[str, int]:
        """Finalize the bag (idempotent); returns the per-topic message counts."""
        return self.writer.close()

    def add_closing_metadata(self, path: Path | None) -> None:
        """The metadata records of ``path`` (JSON {record name: {key: value}}), if it exists by
        now: what is known only once the run is done (a realtime run's timing, which the runner
        writes before it stops the recorder)."""
        if path is None or not path.exists() or self.writer.closed:
            return
        for name, data in json.loads(path.read_text()).items():
            self.writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})


def drain(
    node: RecorderNode,
    executor,
    expected: dict[str, int] | None,
    quiet_s: float,
    max_s: float,
    give_up: Callable[[], bool] | None = None,
) -> None:
    """At stop, take what is still in flight. With ``expected`` (exact counts per topic, the
    runner's completed lockstep runs) wait until every count is reached: a sample the transport
    dropped under load comes back only with the writer's next heartbeat, after any short quiet
    window. Without it (a failed run, a realtime run, a recorder started by hand), wait for
    ``quiet_s`` of silence, then for ``SETTLE_S`` more on a wait-set executor.

    The wait-set executor is there because under heavy load this rclpy's EventsExecutor was seen
    to stop delivering one subscription (/clock stuck at 1755 of 3000 while every other topic was
    complete); a wait-set executor polls every reader itself. With ``expected`` it takes over when
    the events executor makes no progress for a second; without, it always has the last word.
    ``give_up()`` true (a second signal): stop draining now; the bag is finalized with what it has."""
    from rclpy.executors import SingleThreadedExecutor

    def complete(counts: dict[str, int]) -> bool:
        return expected is not None and all(counts.get(t, 0) >= n for t, n in expected.items())

    # a composed recorder is handed every message as it is published: nothing to wait for
    if complete(node.counts()):
        return
    deadline = time.monotonic() + max_s
    before, last_change = -1, time.monotonic()
    switched = False

    def switch() -> None:
        nonlocal executor, switched, last_change
        executor.remove_node(node)
        executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        switched, last_change = True, time.monotonic()

    while time.monotonic() < deadline:
        if give_up is not None and give_up():
            node.get_logger().warning("drain cut short by a second signal")
            return
        executor.spin_once(timeout_sec=0.02)
        counts = node.counts()
        total = sum(counts.values())
        if total != before:
            before, last_change = total, time.monotonic()
        quiet = time.monotonic() - last_change
        if expected is None:
            if quiet >= (SETTLE_S if switched else quiet_s):
                if switched:
                    return
                switch()
            continue
        if complete(counts):
            return
        if not switched and quiet > 1.0:
            short = {t: (counts.get(t, 0), n) for t, n in expected.items() if counts.get(t, 0) < n}
            node.get_logger().warning(f"drain stalled at {short}; switching to a wait-set executor")
            switch()


def stop_drain_s(expected: dict[str, int] | None, drain_max: float, orphaned: bool) -> float:
    """The longest drain at a stop: ``drain_max`` with the expected counts of a completed run (the
    runner's stop gives the recorder STOP_GRACE_S), else at most UNEXPECTED_DRAIN_MAX_S (an
    interrupted or failed run: INTERRUPT_GRACE_S, however long a node that ignored its signal goes
    on publishing), and ORPHAN_DRAIN_MAX_S once the runner is gone."""
    bound = drain_max if expected is not None else min(drain_max, UNEXPECTED_DRAIN_MAX_S)
    return min(bound, ORPHAN_DRAIN_MAX_S) if orphaned else bound


def drain_arrived(
    node: RecorderNode,
    executor,
    stopped_ns: int,
    quiet_s: float,
    max_s: float,
    give_up: Callable[[], bool],
) -> bool:
    """At a stop by hand (``gimbal-ws record``, a node made with ``arrivals``): take every message
    that had arrived before ``stopped_ns`` (system clock): a recorder behind a fast graph holds
    thousands in its readers, which a flat drain window cut off under load. A topic is done once a
    message received after the stop comes (its backlog is taken) or after ``quiet_s`` without one
    (its publisher is silent or gone). At most ``max_s``; ``give_up()`` (a second signal) ends it
    at once. True if every topic was done."""
    deadline = time.monotonic() + max_s
    heard = {t: time.monotonic() for t in node.subscribed}
    seen = dict(node.last_received_ns)
    while time.monotonic() < deadline and not give_up():
        executor.spin_once(timeout_sec=0.02)
        now = time.monotonic()
        pending = False
        for topic in node.subscribed:
            received = node.last_received_ns.get(topic)
            if received is not None and received >= stopped_ns:
                continue  # caught up with the stop
            if received != seen.get(topic):
                seen[topic], heard[topic] = received, now
            if now - heard.setdefault(topic, now) < quiet_s:
                pending = True
        if not pending:
            return True
    return False


def _import_type(type_name: str) -> type:
    import importlib

    pkg, ns, name = msgdefs.normalize_type(type_name).split("/")
    return getattr(importlib.import_module(f"{pkg}.{ns}"), name)


def _parse_meta(items: list[str], from_file: bool) -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {}
    for item in items:
        key, sep, value = item.partition("=")
        name, dot, field = key.partition(".")
        if not sep or not dot or not name or not field:
            raise SystemExit(f"recorder: bad --meta {item!r}: expected NAME.KEY=VALUE")
        out.setdefault(name, {})[field] = Path(value).read_text() if from_file else value
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Record every topic of the ROS graph to one MCAP bag.")
    parser.add_argument("--out", required=True, type=Path, help="bag directory to create")
    parser.add_argument("--meta", action="append", default=[], help="metadata NAME.KEY=VALUE")
    parser.add_argument("--meta-file", action="append", default=[], help="metadata NAME.KEY=FILE")
    parser.add_argument("--exclude", action="append", default=list(DEFAULT_EXCLUDE), help="topic to skip")
    parser.add_argument("--poll-period", type=float, default=0.1, help="discovery period, s")
    parser.add_argument("--metadata-json", type=Path, help="JSON file {record name: {key: value}}")
    parser.add_argument("--drain", type=float, default=DRAIN_S, help="s of quiet to wait for at stop")
    parser.add_argument("--drain-max", type=float, default=DRAIN_MAX_S, help="longest drain at stop, s")
    parser.add_argument(
        "--no-tf", action="store_true", help="do not derive /tf, /tf_static, /robot_description"
    )
    parser.add_argument("--expect", type=Path, help="JSON {topic: count}: at stop, drain until recorded")
    parser.add_argument(
        "--closing-metadata-json",
        type=Path,
        help="JSON file of more metadata records, read at stop if it exists",
    )
    parser.add_argument(
        "--graph-topic",
        action="append",
        default=[],
        help="one of the graph's own topics (gimbal_common.ros.ports): subscribed at start, not on discovery",
    )
    args = parser.parse_args(argv)
    metadata = _parse_meta(args.meta, False)
    if args.metadata_json is not None:
        for name, data in json.loads(args.metadata_json.read_text()).items():
            metadata.setdefault(name, {}).update({str(k): str(v) for k, v in data.items()})
    for name, data in _parse_meta(args.meta_file, True).items():
        metadata.setdefault(name, {}).update(data)

    stop = StopFlag()  # SIGINT/SIGTERM; a second one cuts the drain short; tied to the runner
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop.install()
    unknown = [t for t in args.graph_topic if t not in ports.RECORDED]
    if unknown:
        parser.error(f"--graph-topic {unknown}: not recorded topics of the graph ({sorted(ports.RECORDED)})")
    node = RecorderNode(
        args.out,
        metadata,
        poll_period_s=args.poll_period,
        exclude=args.exclude,
        derive_tf=not args.no_tf,
        graph_topics=args.graph_topic,
    )
    # EventsExecutor driven by spin_once: the fastest way this rclpy takes messages (bench/).
    executor = EventsExecutor()
    executor.add_node(node)
    # its Fast DDS threads wake on every message of the graph: never at the cost of a running node
    scheduling.batch_middleware_threads()
    try:
        # in the executor's own C++ loop, the stop flag checked on a timer (``spin_while``): a loop
        # of spin_once calls ran Python between every two of the graph's messages
        spin_while(executor, node, lambda: not stop.should_stop(), STOP_POLL_S)
        expected = json.loads(args.expect.read_text()) if args.expect and args.expect.exists() else None
        # Orphaned (the runner died): its publishers die with it, so what is in flight comes soon.
        max_s = stop_drain_s(expected, args.drain_max, stop.lifeline.parent_gone())
        drain(node, executor, expected, quiet_s=args.drain, max_s=max_s, give_up=lambda: stop.hurry)
        # Drained: nothing is taken after this, so the counts are the bag's. Reported now, the
        # runner stops the publishers while the bag is closed (gimbal_ws.graph.stopping).
        protocol.emit(protocol.Recorded(node.counts()))
        node.add_closing_metadata(args.closing_metadata_json)
    finally:
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    exit_process(main())
