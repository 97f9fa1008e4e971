"""/diagnostics: the CDR a node publishes decodes to the message rclpy would build from the same
status (lengths equal: only rclpy's padding, which holds whatever memory held, differs), and in
realtime a due report waits for the end of the node's next step."""

from __future__ import annotations

import random

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from gimbal_common.ros import messages
from gimbal_common.ros.diagnostics import NodeDiagnostics
from rclpy.serialization import deserialize_message, serialize_message


def _by_rclpy(t_ns: int, node: str, level: str, text: str, values: dict[str, object]) -> bytes:
    msg = DiagnosticArray()
    msg.header.stamp = messages.stamp(t_ns)
    msg.status = [
        DiagnosticStatus(
            level=messages.LEVELS[level],
            name=f"gimbal_sim: {node}",
            message=text,
            hardware_id="gimbal_sim",
            values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()],
        )
    ]
    return serialize_message(msg)


def _text(rnd: random.Random) -> str:
    return "".join(rnd.choice("abz_: .09°µé") for _ in range(rnd.randrange(0, 12)))


@pytest.mark.parametrize("seed", range(4))
def test_the_cdr_is_the_message_rclpy_serializes(seed: int) -> None:
    rnd = random.Random(seed)
    for _ in range(500):
        values = {_text(rnd): rnd.choice([_text(rnd), rnd.random(), rnd.randrange(-999, 999), True])}
        values.update({_text(rnd): _text(rnd) for _ in range(rnd.randrange(0, 8))})
        if rnd.random() < 0.1:
            values = {}
        args = (rnd.randrange(0, 10**13), _text(rnd), rnd.choice(list(messages.LEVELS)), _text(rnd), values)
        ours, theirs = messages.diagnostics(*args), _by_rclpy(*args)
        assert len(ours) == len(theirs)
        assert deserialize_message(ours, DiagnosticArray) == deserialize_message(theirs, DiagnosticArray)
        assert ours == messages.diagnostics(*args)  # zeroed padding: the same bytes every time


class _Node(NodeDiagnostics):
    """The node API NodeDiagnostics uses, recording what it publishes and its timer."""

    def __init__(self, mode: str) -> None:
        self.sent: list[int] = []
        self.timer = None
        self.t_ns = 0
        self.setup_diagnostics(mode, 1_000_000, lambda: ("OK", "running", {}), stamp_ns=lambda: self.t_ns)

    def counted_publisher(self, _type, _topic, _qos):
        node = self

        class _Pub:
            def publish(self, data: bytes) -> None:
                node.sent.append(deserialize_message(data, DiagnosticArray).header.stamp.nanosec)

        return _Pub()

    def create_timer(self, _period, callback, clock=None):
        self.timer = callback

    def get_name(self) -> str:
        return "probe"


def test_realtime_a_due_report_goes_out_after_the_next_step_not_from_the_timer() -> None:
    node = _Node("realtime")
    node.diagnostics_after_step()
    assert node.sent == []  # nothing due
    node.timer()
    assert node.sent == []  # due: for the end of the next step
    node.t_ns = 5
    node.diagnostics_after_step()
    assert node.sent == [5]
    node.diagnostics_after_step()
    assert node.sent == [5]  # once a period
    node.t_ns = 7
    node.diagnostics_event(7)  # a change inside a step: after it
    assert node.sent == [5]
    node.diagnostics_after_step()
    assert node.sent == [5, 7]


def test_realtime_a_node_that_never_steps_still_reports_from_its_timer() -> None:
    node = _Node("realtime")
    node.timer()
    node.t_ns = 3
    node.timer()  # a whole period due, no step: now
    assert node.sent == [3]
    node.timer()
    assert node.sent == [3, 3]


def test_lockstep_an_event_goes_out_at_once_stamped_with_its_step() -> None:
    node = _Node("lockstep")
    assert node.timer is None
    node.diagnostics_event(9)
    node.diagnostics_after_step()
    assert node.sent == [9]
