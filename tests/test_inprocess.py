"""gimbal_common.ros.inprocess.LocalDelivery: order, batching, errors, close (no ROS: a fake
executor runs the posted tasks; the composed graph's bit-identity is tests/test_graph_lockstep.py)."""

from __future__ import annotations

from collections import deque

from gimbal_common.ros import inprocess
from gimbal_common.ros.inprocess import LocalDelivery


class FakeExecutor:
    def __init__(self) -> None:
        self.tasks: deque = deque()

    def create_task(self, fn) -> None:
        self.tasks.append(fn)

    def run(self) -> int:
        n = 0
        while self.tasks:
            self.tasks.popleft()()
            n += 1
        return n


class FakeNode:
    """What LocalDelivery uses of a GimbalNode."""

    def __init__(self, reads: list[str], publishes: list[str], log: list) -> None:
        self.raw_readers = [
            (t, lambda data, t=t: self._read(t, data), lambda values, t=t: self._read(t, ("taken", values)))
            for t in reads
        ]
        self.log = log
        self.on_read = None  # (topic, data) -> None: what the node does with a message
        self.publishers_by_topic = {t: object() for t in publishes}
        self.local_inputs: set[str] = set()
        self.sends: dict[str, tuple] = {}
        self.stopped_with: int | None = None

    def _read(self, topic: str, data: bytes) -> None:
        self.log.append((self, topic, data))
        if self.on_read is not None:
            self.on_read(topic, data)

    def publish_locally(self, topic, readers, send, _check_every, record=None, takers=()) -> None:
        if readers or record is not None:
            self.sends[topic] = (readers, send, record, takers)

    def publish(self, topic: str, data: bytes) -> None:
        readers, send, record, _takers = self.sends[topic]
        if readers:
            send(readers, data)
        if record is not None:
            record(data)

    def publish_wired(self, topic: str, data: bytes, decoded: tuple) -> None:
        _readers, send, record, takers = self.sends[topic]
        if takers:
            send(takers, decoded)
        if record is not None:
            record(data)

    def request_stop(self, code: int) -> None:
        self.stopped_with = code


def test_connects_readers_and_delivers_in_order_from_the_executor():
    log: list = []
    a = FakeNode(reads=["/x"], publishes=["/y"], log=log)
    b = FakeNode(reads=["/y"], publishes=["/x", "/only_out"], log=log)
    ex = FakeExecutor()
    delivery = LocalDelivery(ex)
    assert delivery.connect([a, b]) == {"/x": 1, "/y": 1}
    assert set(a.sends) == {"/y"} and set(b.sends) == {"/x"}  # nobody here reads /only_out
    assert a.local_inputs == {"/x"} and b.local_inputs == {"/y"}
    b.publish("/x", b"1")
    b.publish("/x", b"2")
    assert log == [] and len(ex.tasks) == 1  # never inside the publisher's call; one task
    ex.run()
    assert [(n, t, d) for n, t, d in log] == [(a, "/x", b"1"), (a, "/x", b"2")]


def test_a_reader_publishing_is_delivered_after_the_current_message():
    log: list = []
    ex = FakeExecutor()
    delivery = LocalDelivery(ex)
    a = FakeNode(reads=["/x"], publishes=["/y"], log=log)
    b = FakeNode(reads=["/y"], publishes=["/x"], log=log)
    delivery.connect([a, b])
    a.on_read = lambda _topic, data: a.publish("/y", data + b"'")
    b.publish("/x", b"m")
    b.publish("/x", b"n")
    ex.run()
    assert [(n, d) for n, _t, d in log] == [(a, b"m"), (a, b"n"), (b, b"m'"), (b, b"n'")]


def test_batches_give_the_executor_its_turn(monkeypatch):
    monkeypatch.setattr(inprocess, "BATCH", 3)
    log: list = []
    ex = FakeExecutor()
    delivery = LocalDelivery(ex)
    a = FakeNode(reads=["/x"], publishes=["/x"], log=log)
    delivery.connect([a])
    for i in range(7):
        a.publish("/x", bytes([i]))
    assert ex.run() == 3  # 3 + 3 + 1
    assert [d for _n, _t, d in log] == [bytes([i]) for i in range(7)]
    assert delivery.delivered == 7


def test_a_reader_that_raises_stops_every_node_with_code_1(capsys):
    ex = FakeExecutor()
    delivery = LocalDelivery(ex)
    log: list = []
    a = FakeNode(reads=["/x"], publishes=["/x"], log=log)
    b = FakeNode(reads=[], publishes=[], log=log)
    delivery.connect([a, b])

    def bad(_data: bytes) -> None:
        raise ValueError("broken reader")

    a.on_read = lambda _topic, _data: bad(_data)
    a.publish("/x", b"1")
    a.publish("/x", b"2")
    ex.run()  # the task does not raise
    assert a.stopped_with == 1 and b.stopped_with == 1
    assert "broken reader" in capsys.readouterr().err
    assert len(log) == 1  # the second message was dropped with the queue
    a.publish("/x", b"3")  # closed: nothing more is delivered
    assert ex.run() == 0 and len(log) == 1


def test_connect_hands_the_recorded_topics_to_record_as_they_are_published():
    log: list = []
    recorded: list = []
    ex = FakeExecutor()
    delivery = LocalDelivery(ex)
    a = FakeNode(reads=[], publishes=["/x", "/y"], log=log)
    b = FakeNode(reads=["/x"], publishes=[], log=log)
    delivery.connect([a, b], record=lambda t: lambda d: recorded.append((t, d)), recorded={"/x"})
    a.publish("/x", b"1")
    assert set(a.sends) == {"/x"}  # /y: read and recorded by nobody here
    assert recorded == [("/x", b"1")] and log == []  # recorded at once, delivered from the executor
    ex.run()
    assert log == [(b, "/x", b"1")]


def test_a_message_object_is_serialized_once_for_the_readers_and_the_recorder(monkeypatch):
    """GimbalNode.publish_locally: the CDR of a message object (e.g. /diagnostics) is made once and
    handed to both; DDS gets the object only while someone outside listens."""
    from types import SimpleNamespace

    import rclpy.serialization
    from geometry_msgs.msg import Vector3Stamped
    from gimbal_common.ros.node import GimbalNode

    calls: list = []
    real = rclpy.serialization.serialize_message
    monkeypatch.setattr(rclpy.serialization, "serialize_message", lambda m: calls.append(m) or real(m))
    pub = SimpleNamespace(get_subscription_count=lambda: 1)
    dds: list = []
    node = SimpleNamespace(publishers_by_topic={"/v": pub}, _dds_publish={"/v": dds.append}, sent={"/v": 0})
    sent: list = []
    recorded: list = []
    GimbalNode.publish_locally(node, "/v", [print], lambda r, d: sent.append(d), 10, recorded.append)
    msg = Vector3Stamped()
    msg.vector.y = 2.5
    pub.publish(msg)
    assert len(calls) == 1 and sent == recorded == [real(msg)]
    assert dds == [] and node.sent["/v"] == 1  # one subscription matched: the local reader's own


def test_close_drops_the_queue_and_later_messages():
    log: list = []
    ex = FakeExecutor()
    delivery = LocalDelivery(ex)
    a = FakeNode(reads=["/x"], publishes=["/x"], log=log)
    delivery.connect([a])
    a.publish("/x", b"1")
    delivery.close()
    a.publish("/x", b"2")
    ex.run()
    assert log == []


def test_nodes_in_one_process_get_each_message_once_and_outside_listeners_still_hear_it(ros_domain):
    """Real nodes: the in-process reader gets every message once (its DDS copy is dropped), DDS
    carries the topic only while a subscriber outside the delivery listens."""
    import rclpy
    from geometry_msgs.msg import Vector3Stamped
    from gimbal_common.ros import qos, wire
    from gimbal_common.ros.node import GimbalNode
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        talker, reader = GimbalNode("talker", context=context), GimbalNode("reader", context=context)
        outsider = rclpy.create_node("outsider", context=context)
        executor = EventsExecutor(context=context)
        pub = talker.counted_publisher(Vector3Stamped, "/t/rate", qos.LOOP)
        got: list[tuple] = []
        reader.wire_subscription(Vector3Stamped, "/t/rate", got.append, qos.LOOP)
        delivery = LocalDelivery(executor)
        assert delivery.connect([talker, reader]) == {"/t/rate": 1}
        for node in (talker, reader, outsider):
            executor.add_node(node)

        def spin_until(condition, limit_s: float = 10.0) -> None:
            import time

            deadline = time.monotonic() + limit_s
            while not condition() and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
            assert condition()

        spin_until(lambda: pub.get_subscription_count() == 1)  # the reader's own DDS subscription
        pub.publish(wire.los_rate(1, (0.0, 1.0, 0.0)))
        spin_until(lambda: len(got) == 1)
        heard: list = []
        outsider.create_subscription(Vector3Stamped, "/t/rate", heard.append, qos.LOOP)
        spin_until(lambda: pub.get_subscription_count() == 2)
        n = 1 + inprocess.MATCH_CHECK_EVERY  # the outsider is heard from the next look on
        for k in range(2, n + 1):
            pub.publish(wire.los_rate(k, (0.0, float(k), 0.0)))
        spin_until(lambda: len(heard) >= 1 and len(got) == n)
        for _ in range(5):  # a DDS copy for the reader would come within these
            executor.spin_once(timeout_sec=0.02)
        assert len(got) == n and talker.sent["/t/rate"] == n
        assert [m.vector.y for m in heard] == [float(n)]
        executor.shutdown()
        for node in (talker, reader, outsider):
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_a_wired_message_hands_the_readers_its_tuple_and_the_recorder_and_dds_its_bytes():
    """GimbalNode.publish_locally's publish_wired: the readers here are handed the decoded tuple (no
    decoding), the recorder and DDS (someone outside listens) the bytes; counted once."""
    from types import SimpleNamespace

    from gimbal_common.ros import wire
    from gimbal_common.ros.node import GimbalNode

    matched = [1]
    pub = SimpleNamespace(get_subscription_count=lambda: matched[0])
    dds: list = []
    node = SimpleNamespace(publishers_by_topic={"/v": pub}, _dds_publish={"/v": dds.append}, sent={"/v": 0})
    sent: list = []
    recorded: list = []

    def never(_data):
        raise AssertionError("a wired message reached a reader of bytes")

    take = object()
    GimbalNode.publish_locally(
        node, "/v", [never], lambda r, d: sent.append((r, d)), 1, recorded.append, [take]
    )
    wired = wire.los_rate_wired(5, (1.0, 2.0, 3.0))
    pub.publish_wired(wired)
    matched[0] = 2  # someone outside the process subscribes: DDS carries the bytes
    pub.publish_wired(wired)
    assert sent == [([take], wired[1])] * 2 and recorded == [wired[0]] * 2
    assert dds == [wired[0]] and node.sent["/v"] == 2


def test_connect_hands_each_publisher_the_takers_of_its_topics_readers_in_their_order():
    log: list = []
    ex = FakeExecutor()
    a = FakeNode(reads=["/x"], publishes=[], log=log)
    b = FakeNode(reads=["/x"], publishes=["/x"], log=log)
    LocalDelivery(ex).connect([a, b])
    b.publish_wired("/x", b"cdr", (7, 1.0))
    ex.run()
    assert log == [(a, "/x", ("taken", (7, 1.0))), (b, "/x", ("taken", (7, 1.0)))]
