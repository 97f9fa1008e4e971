"""ProcessWriter: a bag written by a child process is the bag RunWriter writes for the same calls."""

from __future__ import annotations

import pytest
from mcap.reader import make_reader

from gimbal_ws.recording.synthetic import write_synthetic_run
from gimbal_ws.recording.writer import RunWriter
from gimbal_ws.recording.writer_process import ProcessWriter, WriterProcessError


def _messages(tmp_path):
    """A synthetic run's metadata, topics and messages, in the order written."""
    src = tmp_path / "src"
    write_synthetic_run(src, steps=400, split_voltage=True)
    with open(src / "src_0.mcap", "rb") as f:
        reader = make_reader(f)
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata() if m.name != "rosbag2"}
        msgs, topics = [], {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            topics.setdefault(channel.topic, schema.name)
            msgs.append((channel.topic, message.data, message.log_time, message.publish_time))
    return meta, topics, msgs


def _write(cls, path, meta, topics, msgs):
    writer = cls(path, meta)
    for topic, type_name in topics.items():
        writer.add_topic(topic, type_name)
    for i, (topic, data, log_time, publish_time) in enumerate(msgs):
        writer.write(topic, data, log_time, publish_time)
        if i == len(msgs) // 2:
            writer.add_metadata("midway", {"at": str(i)})
    writer.add_metadata("closing", {"k": "v"})
    return writer.close()


def test_the_same_bytes_as_run_writer(tmp_path):
    meta, topics, msgs = _messages(tmp_path)
    a = _write(RunWriter, tmp_path / "a" / "run", meta, topics, msgs)
    b = _write(ProcessWriter, tmp_path / "b" / "run", meta, topics, msgs)
    assert a == b and sum(b.values()) == len(msgs)
    for name in ("run_0.mcap", "metadata.yaml"):
        assert (tmp_path / "a" / "run" / name).read_bytes() == (tmp_path / "b" / "run" / name).read_bytes()


def test_an_existing_bag_is_refused_in_this_process(tmp_path):
    meta, topics, msgs = _messages(tmp_path)
    _write(RunWriter, tmp_path / "run", meta, topics, msgs[:10])
    with pytest.raises(FileExistsError, match="a bag directory holds one run"):
        ProcessWriter(tmp_path / "run", meta)


def test_a_parent_gone_leaves_a_readable_bag(tmp_path):
    """The pipe closing without a close (the graph's process died): the child closes the bag with
    every message it was sent."""
    meta, topics, msgs = _messages(tmp_path)
    writer = ProcessWriter(tmp_path / "run", meta)
    for topic, type_name in topics.items():
        writer.add_topic(topic, type_name)
    for topic, data, log_time, publish_time in msgs:
        writer.write(topic, data, log_time, publish_time)
    writer.maybe_flush()
    writer._drain_out(block=True)  # noqa: SLF001 - what a dying process had handed over
    writer._proc.stdin.close()  # noqa: SLF001
    assert writer._proc.wait(30) == 0  # noqa: SLF001
    with open(tmp_path / "run" / "run_0.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics.message_count == len(msgs)
    with pytest.raises(WriterProcessError):
        writer.close()


def test_bad_times_are_refused_at_the_call(tmp_path):
    meta, topics, _ = _messages(tmp_path)
    writer = ProcessWriter(tmp_path / "run", meta)
    writer.add_topic("/clock", topics["/clock"])
    with pytest.raises(ValueError, match="log or publish time"):
        writer.write("/clock", b"\x00" * 12, -1)
    with pytest.raises(KeyError, match="not registered"):
        writer.write("/nope", b"", 0)
    assert writer.close() == {"/clock": 0}
