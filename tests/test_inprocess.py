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
        self.raw_readers = [(t, lambda data, t=t: self._read(t, data)) for t in reads]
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

    def publish_locally(self, topic, readers, send) -> None:
        self.sends[topic] = (readers, send)

    def publish(self, topic: str, data: bytes) -> None:
        readers, send = self.sends[topic]
        send(readers, data)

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
