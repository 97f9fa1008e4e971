"""In-process delivery between the nodes of one process (``gimbal_ws.graph.composed``), as rclcpp's
intra-process communication does for components: a message one node publishes reaches the other
nodes' subscriptions of its topic in this process without going through DDS.

What it replaces: every message of a composed step went through Fast DDS twice, its publish (the
writer's history, the matched readers' histories, the listener's event) and the EventsExecutor's
take and dispatch; together a large share of the composed process's CPU (bench/README.md,
a composed step). With ``LocalDelivery`` a node's publisher of a topic that nodes of this process read
(through ``GimbalNode.wire_subscription``) hands the CDR bytes to those readers instead:

* the readers run from the executor, never inside the publisher's call: a message joins a queue,
  and one executor task (``Executor.create_task``) runs what is queued, one message to completion
  (every reader of it) before the next, at most ``BATCH`` of them before it posts itself again,
  so timers (the plant's progress and stall watch, the stop check of ``spin_while``) and DDS events
  keep their turn. The order a node sees is the order the messages were published.
* DDS still carries the message when something outside this process subscribes to the topic
  (``gimbal-ws topic echo``, a bag recorder, rviz): the publisher's matched subscriptions minus this
  process's own readers, asked every ``MATCH_CHECK_EVERY`` messages (the count is a call into Fast
  DDS that cost ~5 % of the process at every publish), so such a subscriber hears the topic from at
  most that many messages after it matched; nobody outside: no DDS publish at all, also for the
  topics no node here reads (the recorder has them in-process). The local readers' DDS
  subscriptions stay (the plant's start handshake counts them as matched) but drop what DDS
  delivers: in-process they have it already.
* A reader that raises: the traceback is printed and every node stops with exit code 1 (the
  runner reports the process's exit); an exception must not leave the task (rclpy's
  EventsExecutor crashes on a task that raises).
* ``close()`` (a composed process's stop, before the recorder drains) drops what is queued and
  delivers nothing more: the graph stops stepping.

The messages are the very bytes DDS would carry (a reader here is handed the tuple its decoding
gives for them, made with them by ``wire.*_wired``: tests/test_ros_wire.py), read by the same input
checks, and each node still steps only when its lockstep inputs are complete, so a composed run
computes and records what a run of one process per node does (tests/test_graph_lockstep.py).
"""

from __future__ import annotations

import sys
import traceback
from collections import deque
from collections.abc import Callable, Collection, Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from gimbal_common.ros.node import GimbalNode

Reader = Callable[[bytes], None]
Taker = Callable[[tuple], None]  # a reader of the tuple its CDR reader decodes (wire.*_wired)

BATCH = 200  # messages one executor task delivers (about 20 steps of a composed graph)
MATCH_CHECK_EVERY = 100  # messages of a publisher between two looks at its matched subscriptions


class LocalDelivery:
    """The queue and the executor task of one process's in-process delivery."""

    def __init__(self, executor) -> None:
        self._post = executor.create_task
        self._queue: deque[tuple[Sequence[Reader] | Sequence[Taker], bytes | tuple]] = deque()
        self._posted = False
        self._closed = False
        self._nodes: list[GimbalNode] = []
        self.delivered = 0

    def connect(
        self,
        nodes: Sequence[GimbalNode],
        record: Callable[[str], Callable[[bytes], None]] | None = None,
        recorded: Collection[str] = (),
    ) -> dict[str, int]:
        """Deliver in-process every topic that a node of ``nodes`` publishes and another (or the
        same) reads, hand every message of their topics of ``recorded`` to ``record(topic)(cdr)``
        (a recorder in this process: one sink per topic and publisher, asked for once), and publish
        each of their topics on DDS only while someone outside listens; returns the number of
        local readers per topic read here."""
        self._nodes = list(nodes)
        readers: dict[str, list[Reader]] = {}
        takers: dict[str, list[Taker]] = {}
        for node in nodes:
            for topic, read, take in node.raw_readers:
                readers.setdefault(topic, []).append(read)
                takers.setdefault(topic, []).append(take)
        for node in nodes:
            for topic in list(node.publishers_by_topic):
                local, local_takers = tuple(readers.get(topic, ())), tuple(takers.get(topic, ()))
                to_record = record(topic) if record is not None and topic in recorded else None
                node.publish_locally(topic, local, self.send, MATCH_CHECK_EVERY, to_record, local_takers)
        for node in nodes:
            node.local_inputs.update(t for t, *_read in node.raw_readers if t in readers)
        return {topic: len(r) for topic, r in readers.items()}

    def send(self, readers: Sequence[Reader] | Sequence[Taker], data: bytes | tuple) -> None:
        """Queue ``data`` for ``readers`` (CDR bytes for readers of bytes, a decoded tuple for
        takers)."""
        if self._closed:
            return
        self._queue.append((readers, data))
        if not self._posted:
            self._posted = True
            self._post(self._run)

    def _run(self) -> None:
        queue = self._queue
        try:
            for _ in range(BATCH):
                if not queue:
                    break
                readers, data = queue.popleft()
                for read in readers:
                    read(data)
                self.delivered += 1
        except Exception:  # noqa: BLE001  (never out of the task: see the module's docstring)
            traceback.print_exc(file=sys.stderr)
            self.close()
            for node in self._nodes:
                node.request_stop(1)
            return
        if queue and not self._closed:
            self._post(self._run)
        else:
            self._posted = False

    def close(self) -> None:
        self._closed = True
        self._queue.clear()


class LocalPublishing:
    """GimbalNode's side of in-process delivery: its counted publishers handed to local readers."""

    def publish_locally(
        self,
        topic: str,
        readers: Sequence[Callable[[bytes], None]],
        send: Callable[[Sequence, bytes], None],
        check_every: int,
        record: Callable[[bytes], None] | None = None,
        takers: Sequence[Callable[[tuple], None]] = (),
    ) -> None:
        """Hand what this node's counted publisher of ``topic`` publishes to ``readers`` of this
        process (none: nobody here reads it) through ``send``
        (``LocalDelivery``), and to ``record(cdr)`` (a recorder's sink of the topic in this
        process: ``gimbal_ws.graph.composed``), still counted: a message object is serialized
        once for all three. DDS carries it only while more subscriptions are matched than these readers
        (someone outside the process listens), which is asked every ``check_every`` messages (the
        count is a call into Fast DDS). Its ``publish_wired((cdr, decoded))`` (``wire.*_wired``)
        hands ``takers`` (``readers``' takers of decoded tuples, in the same order) the tuple their
        readers would decode from ``cdr``, and ``cdr`` itself to DDS and the recorder: no reader
        in this process decodes the bytes a node here packed. The tuple is shared by the readers of
        one message (its JointState names list too): a reader must not change what it is given."""
        from rclpy.serialization import serialize_message

        pub = self.publishers_by_topic[topic]
        dds_publish = self._dds_publish[topic]
        matched = pub.get_subscription_count
        n_local = len(readers)
        sent = self.sent
        countdown, outside = 0, False

        def publish_wired(wired) -> None:
            nonlocal countdown, outside
            data, decoded = wired
            if countdown == 0:
                countdown, outside = check_every, matched() > n_local
            countdown -= 1
            if outside:
                dds_publish(data)
            sent[topic] += 1
            if decoded is None:  # bytes alone (publish): the readers decode them
                if readers:
                    send(readers, data)
            elif takers:
                send(takers, decoded)
            if record is not None:
                record(data)

        def publish(msg) -> None:  # CDR bytes or a message object (serialized once for all)
            publish_wired((msg if isinstance(msg, bytes) else serialize_message(msg), None))

        pub.publish = publish
        pub.publish_wired = publish_wired
