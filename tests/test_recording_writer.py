"""RunWriter output: a rosbag2-compatible MCAP bag that rosbags and mcap+mcap_ros2 read in full."""

from __future__ import annotations

import yaml
from gimbal_common.ros import ports
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from gimbal_ws.recording import msgdefs
from gimbal_ws.recording.synthetic import write_synthetic_run

STEPS = 300


def _bag(tmp_path, **kw):
    bag = tmp_path / "run"
    counts = write_synthetic_run(bag, steps=STEPS, split_voltage=True, **kw)
    return bag, counts


def test_counts_and_metadata_yaml(tmp_path):
    bag, counts = _bag(tmp_path)
    assert set(counts) == set(ports.RECORDED)
    assert all(
        counts[t] == STEPS for t in ports.RECORDED if t not in ("/gimbal/motor/voltage", "/diagnostics")
    )
    assert counts["/gimbal/motor/voltage"] == 2 * STEPS  # one message per joint per step
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["run_0.mcap"]
    assert info["message_count"] == sum(counts.values())
    assert info["duration"]["nanoseconds"] == (STEPS - 1) * 1_000_000
    by_topic = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    for topic, type_name in ports.RECORDED.items():
        md = by_topic[topic]["topic_metadata"]
        assert md["type"] == type_name and md["serialization_format"] == "cdr"
        assert md["type_description_hash"].startswith("RIHS01_")
        assert md["offered_qos_profiles"][0]["reliability"] == "reliable"
        assert by_topic[topic]["message_count"] == counts[topic]


def test_rosbags_reads_every_message(tmp_path):
    bag, counts = _bag(tmp_path)
    seen: dict[str, list[int]] = {}
    with AnyReader([bag]) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == counts
        for conn, t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = msg.clock if conn.topic == "/clock" else msg.header.stamp
            assert stamp.sec * 10**9 + stamp.nanosec == t  # log time = header stamp
            seen.setdefault(conn.topic, []).append(t)
    for topic, times in seen.items():
        assert len(times) == counts[topic]
        step = 2 if topic == "/gimbal/motor/voltage" else 1
        assert all(b > a for a, b in zip(times[::step], times[step::step], strict=False)), topic


def test_mcap_ros2_decodes_every_message_and_records(tmp_path):
    bag, counts = _bag(tmp_path)
    with (bag / "run_0.mcap").open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        for schema in summary.schemas.values():
            assert schema.data.decode() == msgdefs.full_definition(schema.name)
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert all("offered_qos_profiles" in c.metadata for c in summary.channels.values())
        assert {ci.compression for ci in summary.chunk_indexes} == {"zstd"}
        n = {t: 0 for t in counts}
        for _s, channel, _m, decoded in reader.iter_decoded_messages():
            n[channel.topic] += 1
            if channel.topic == "/gimbal/gyro":
                assert decoded.orientation_covariance[0] == -1.0
        assert n == counts
        records = {m.name: m.metadata for m in reader.iter_metadata()}
    assert records["run"]["scenario"] == "synthetic_step"
    assert "text" in records["scenario"] and "controller" in records["parameters"]
    assert "python" in records["versions"] and "mcap" in records["versions"]
    bag_info = yaml.safe_load(records["rosbag2"]["serialized_metadata"])
    assert bag_info["message_count"] == sum(counts.values())


def test_full_definition_has_rosbag2_layout():
    text = msgdefs.full_definition("geometry_msgs/msg/Vector3Stamped")
    sep = "\n" + "=" * 80 + "\n"
    parts = text.split(sep)
    assert [p.splitlines()[0] for p in parts[1:]] == [
        "MSG: geometry_msgs/Vector3",
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]
    assert parts[0] == msgdefs.msg_text("geometry_msgs/msg/Vector3Stamped")


def test_writer_refuses_an_existing_bag(tmp_path):
    import pytest

    from gimbal_ws.recording import RunWriter

    bag, _ = _bag(tmp_path)
    with pytest.raises(FileExistsError):
        RunWriter(bag)


def _messages_of(bag_file):
    with open(bag_file, "rb") as f:
        reader = make_reader(f)
        out = [
            (c.topic, m.sequence, m.log_time, m.publish_time, m.data) for _s, c, m in reader.iter_messages()
        ]
        summary = reader.get_summary()
    return out, {c.topic: c.metadata for c in summary.channels.values()}


def test_stamped_sinks_write_what_write_at_the_stamp_writes(tmp_path):
    """RunWriter.stamped_sink (a composed graph's recorder): the same messages, stamps, sequence
    numbers, order and channels as ``write(topic, cdr, stamp, stamp)``, joint states' /tf included
    (derived a batch at a time), across chunks and with a message of another layout among them."""
    from gimbal_common.ros import topics, wire

    from gimbal_ws.recording.writer import RunWriter

    def messages(k: int):
        t = k * 1_000_000 + 7
        yield topics.CLOCK, wire.clock(t)
        position = (0.01 * k, -0.02 * k) if k != 40 else (0.1, 0.2, 0.3, 0.4)  # one of another layout
        yield topics.JOINT_STATES, wire.joint_states(t, position, position, position)
        yield topics.LOS_RATE, wire.los_rate(t, (0.1, float(k), -0.3))
        yield topics.GYRO, wire.gyro(t, (0.0, 1.0, float(k)), 0.01)

    def record(path, with_sinks: bool) -> None:
        writer = RunWriter(path, {"run": {"k": "v"}}, derive_tf=True, chunk_bytes=4096)
        for topic in (topics.CLOCK, topics.JOINT_STATES, topics.LOS_RATE, topics.GYRO):
            writer.add_topic(topic, ports.RECORDED[topic])
        sinks = {t: writer.stamped_sink(t) for t in writer.topics} if with_sinks else {}
        for k in range(300):
            for topic, data in messages(k):
                if with_sinks:
                    sinks[topic](data)
                else:
                    writer.write(topic, data, wire.stamp_ns(data), wire.stamp_ns(data))
            if k == 150:
                writer.flush()
        writer.close()
        if with_sinks:
            sinks[topics.CLOCK](wire.clock(1))  # closed: nothing more

    record(tmp_path / "a", with_sinks=False)
    record(tmp_path / "b", with_sinks=True)
    a, channels_a = _messages_of(tmp_path / "a" / "a_0.mcap")
    b, channels_b = _messages_of(tmp_path / "b" / "b_0.mcap")
    assert len(a) == 300 * 5 + 2  # a /tf for every joint state; /tf_static, /robot_description
    assert b == a and channels_b == channels_a
