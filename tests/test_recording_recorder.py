"""The recorder node as a real process in the test session's private domain."""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

import pytest
import rclpy
import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from gimbal_common import protocol
from gimbal_ws.recording.synthetic import stamp

pytestmark = [pytest.mark.ros, pytest.mark.timeout(60)]
N = 200
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture
def publisher(ros_domain):
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("test_publisher", context=ctx)
    pubs = {
        "/gimbal/joint_states": node.create_publisher(JointState, "/gimbal/joint_states", QOS),
        "/clock": node.create_publisher(Clock, "/clock", QOS),
    }
    try:
        yield node, pubs
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def _start(ros_procs, bag: Path, reports: protocol.Channel | None = None):
    """The recorder; ``reports``: the channel its protocol reports go to (as the runner gives)."""
    extra = {"env": {**os.environ, **reports.env}, "pass_fds": reports.pass_fds} if reports else {}
    proc = ros_procs.start(
        [
            sys.executable,
            "-m",
            "gimbal_ws.recording.recorder_node",
            "--out",
            str(bag),
            "--meta",
            "run.scenario=recorder_test",
            "--poll-period",
            "0.05",
            "--no-tf",
        ],
        **extra,
    )  # fmt: skip  (the derived /tf is tested in test_tf_urdf.py and test_live_by_hand.py)
    if reports:
        reports.started()
    return proc


def _wait_subscribed(pubs, proc, timeout=10.0) -> None:
    deadline = time.monotonic() + timeout
    while any(p.get_subscription_count() < 1 for p in pubs.values()):
        assert proc.poll() is None, proc.stdout.read()
        assert time.monotonic() < deadline, "recorder did not subscribe"
        time.sleep(0.05)


def _publish(pubs, ks) -> None:
    for k in ks:
        t = k * 1_000_000
        js = JointState(name=["azimuth", "elevation"], position=[0.001 * k, 0.0], velocity=[0.0, 0.0])
        js.header.stamp = stamp(t)
        pubs["/gimbal/joint_states"].publish(js)
        pubs["/clock"].publish(Clock(clock=stamp(t)))


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_records_and_finalizes_on_signal(ros_procs, publisher, tmp_path, sig):
    _node, pubs = publisher
    bag = tmp_path / "rec"
    reports = protocol.Channel()
    proc = _start(ros_procs, bag, reports)
    _wait_subscribed(pubs, proc)
    _publish(pubs, range(N))
    time.sleep(0.5)  # delivery to the reader (reliable, keep-all)
    proc.send_signal(sig)
    out, _ = proc.communicate(timeout=10)
    assert proc.returncode == 0, out
    assert "GIMBAL_" not in out  # the reports have a channel of their own
    (counts,) = [r.counts for r in reports.reports() if isinstance(r, protocol.Recorded)]
    assert counts == {"/gimbal/joint_states": N, "/clock": N}
    # Finalized: summary present, rosbags and mcap read every message, log time = header stamp.
    mcap_file = bag / "rec_0.mcap"
    with mcap_file.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == 2 * N
        times = [(c.topic, m.log_time) for _s, c, m in reader.iter_messages()]
    for topic in counts:
        assert [t for tp, t in times if tp == topic] == [k * 1_000_000 for k in range(N)]
    with AnyReader([bag]) as r:
        assert {c.topic: c.msgcount for c in r.connections} == counts
        for c, _t, raw in r.messages():
            r.deserialize(raw, c.msgtype)
        # The publishers' offered QoS as discovery reports it (history/depth are not advertised).
        qos = r.connections[0].ext.offered_qos_profiles
        assert len(qos) == 1 and qos[0].reliability.name == "RELIABLE"


def test_a_publisher_that_goes_on_does_not_hold_the_stop_past_the_runners_grace(
    ros_procs, publisher, tmp_path
):
    # An interrupted run's node that ignores its signal keeps the recorder's quiet drain from ever
    # being quiet: the drain ends within its bound and the bag is closed before the runner's
    # SIGKILL (INTERRUPT_GRACE_S), with what it has.
    from gimbal_ws.common.process import INTERRUPT_GRACE_S

    _node, pubs = publisher
    bag = tmp_path / "busy"
    proc = _start(ros_procs, bag)
    _wait_subscribed(pubs, proc)
    _publish(pubs, range(N))
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    signalled, k = time.monotonic(), N
    while proc.poll() is None and time.monotonic() - signalled < 3 * INTERRUPT_GRACE_S:
        _publish(pubs, [k])  # every 5 ms, on and on
        k += 1
        time.sleep(0.005)
    took = time.monotonic() - signalled
    out, _ = proc.communicate(timeout=10)
    assert proc.returncode == 0, out
    assert took < INTERRUPT_GRACE_S, f"the recorder took {took:.1f} s to stop"
    with (bag / "busy_0.mcap").open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics.message_count >= 2 * N
    assert (bag / "metadata.yaml").exists()


def test_sigkill_leaves_file_readable_up_to_last_chunk(ros_procs, publisher, tmp_path):
    _node, pubs = publisher
    bag = tmp_path / "killed"
    proc = _start(ros_procs, bag)
    _wait_subscribed(pubs, proc)
    _publish(pubs, range(N))
    time.sleep(1.6)  # > FLUSH_INTERVAL_S: the recorder's timer closes and flushes that chunk
    _publish(pubs, range(N, 2 * N))
    time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=5)
    assert not (bag / "metadata.yaml").exists()
    stamps = []
    with (bag / "killed_0.mcap").open("rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if type(record).__name__ == "Message":
                    stamps.append(record.log_time)
        except (McapError, EOFError, ValueError):
            pass  # the open chunk after the last flush is lost
    js = sorted(stamps)
    # Every message of the first batch survived; nothing after the kill was invented.
    assert len(js) >= 2 * N
    assert js[: 2 * N : 2] == [k * 1_000_000 for k in range(N)]


class _StalledExecutor:
    """An executor that delivers nothing, as this rclpy's EventsExecutor once did for one
    subscription under heavy load."""

    def remove_node(self, node) -> None:
        pass

    def spin_once(self, timeout_sec: float) -> None:
        time.sleep(timeout_sec)


def test_drain_takes_over_from_a_stalled_executor(publisher, tmp_path):
    """Without expected counts (a failed or realtime run) the drain's last word belongs to a
    wait-set executor, so messages a stalled events executor never delivered are still recorded."""
    from gimbal_ws.recording.recorder_node import RecorderNode, drain

    node, pubs = publisher
    recorder = RecorderNode(tmp_path / "rec", context=node.context, poll_period_s=0.05, derive_tf=False)
    try:
        deadline = time.monotonic() + 10.0
        while any(p.get_subscription_count() < 1 for p in pubs.values()):
            assert time.monotonic() < deadline, "recorder did not subscribe"
            recorder.poll_topics()
            time.sleep(0.05)
        _publish(pubs, range(N))
        drain(recorder, _StalledExecutor(), None, quiet_s=0.2, max_s=10.0)
        assert recorder.close() == {"/gimbal/joint_states": N, "/clock": N}
    finally:
        recorder.close()
        recorder.destroy_node()


def test_graph_topics_are_subscribed_at_start_and_registered_when_published(publisher, tmp_path):
    """``graph_topics``: readers exist before any publisher (a publisher matches the recorder as
    soon as discovery pairs them); a topic enters the bag only once someone publishes it, with
    what its publishers offer (one never published is not in the bag)."""
    from gimbal_ws.recording.recorder_node import RecorderNode

    node, pubs = publisher
    graph = ["/gimbal/joint_states", "/clock", "/gimbal/gyro"]
    recorder = RecorderNode(
        tmp_path / "rec", context=node.context, poll_period_s=0.05, derive_tf=False, graph_topics=graph
    )
    try:
        assert recorder.subscribed == set(graph)  # at construction, a publisher or not
        assert "/gimbal/gyro" not in recorder.writer.topics  # nobody publishes it
        deadline = time.monotonic() + 10.0
        while any(p.get_subscription_count() < 1 for p in pubs.values()):
            assert time.monotonic() < deadline, "publishers did not match the recorder"
            time.sleep(0.05)
        _publish(pubs, range(N))
        executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
        executor.add_node(recorder)
        while sum(recorder.counts().values()) < 2 * N:
            assert time.monotonic() < deadline + 10.0, f"recorded {recorder.counts()}"
            executor.spin_once(timeout_sec=0.05)
        counts = recorder.close()
        assert counts == {"/gimbal/joint_states": N, "/clock": N}
        executor.remove_node(recorder)
    finally:
        recorder.close()
        recorder.destroy_node()
    with (tmp_path / "rec" / "rec_0.mcap").open("rb") as f:
        summary = make_reader(f).get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    assert set(channels) == {"/gimbal/joint_states", "/clock"}
    assert "depth: 1000" in channels["/clock"].metadata["offered_qos_profiles"]  # the publisher's


def test_local_topics_are_handed_over_not_subscribed(publisher, tmp_path):
    """``local_topics`` (a composed graph's own publications): registered at start with one offered
    profile per publisher, never subscribed (the publisher sees no recorder reader), and written as
    ``record_local`` hands them, bytes and stamp as DDS would have delivered them."""
    from gimbal_common.ros import wire

    from gimbal_ws.recording.qos import offered
    from gimbal_ws.recording.recorder_node import RecorderNode

    node, pubs = publisher
    local = {"/gimbal/joint_states": 1, "/diagnostics": 3}
    recorder = RecorderNode(
        tmp_path / "rec", context=node.context, poll_period_s=0.05, derive_tf=False, local_topics=local
    )
    try:
        assert recorder.local_topics == set(local)
        assert not recorder.subscribed & set(local)
        for k in range(N):
            recorder.record_local(
                "/gimbal/joint_states", wire.joint_states(k * 1_000_000, (0.1, 0.2), (0, 0), (0, 0))
            )
        deadline = time.monotonic() + 10.0  # discovery shows the test's publisher of the topic...
        while "/gimbal/joint_states" not in dict(recorder.get_topic_names_and_types()):
            assert time.monotonic() < deadline, "the publisher was not discovered"
            time.sleep(0.05)
        recorder.poll_topics()  # ...and the recorder does not subscribe to it
        assert "/gimbal/joint_states" not in recorder.subscribed
        assert recorder.close()["/gimbal/joint_states"] == N
    finally:
        recorder.close()
        recorder.destroy_node()
    with (tmp_path / "rec" / "rec_0.mcap").open("rb") as f:
        reader = make_reader(f)
        channels = {c.topic: c for c in reader.get_summary().channels.values()}
        stamps = [m.log_time for _s, _c, m in reader.iter_messages(topics=["/gimbal/joint_states"])]
    assert stamps == [k * 1_000_000 for k in range(N)]
    profiles = yaml.safe_load(channels["/diagnostics"].metadata["offered_qos_profiles"])
    assert profiles == [offered("/diagnostics").to_rosbag2()] * 3


def test_type_support_without_the_message_generator():
    """A node process imports message type support without rosidl_generator_py's code generator."""
    import subprocess

    code = (
        "import sys\n"
        "from gimbal_common.ros.typesupport import skip_generator\n"
        "skip_generator()\n"
        "from geometry_msgs.msg import Vector3Stamped\n"
        "from rclpy.type_support import check_for_type_support\n"
        "check_for_type_support(Vector3Stamped)\n"
        "assert Vector3Stamped._TYPE_SUPPORT is not None\n"
        "assert 'rosidl_generator_py.generate_py_impl' not in sys.modules\n"
        "assert 'lark' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
