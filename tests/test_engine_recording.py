"""The engine's recording is its traces: what ``run_engine`` returns in memory (and the batch's
metrics use) equals what ``load_traces`` reads back from the bag it wrote, every field, bit for bit.
The bulk writer and reader give what the message-by-message paths give."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from mcap.reader import make_reader

from gimbal_ws.analysis.metrics import compute_metrics
from gimbal_ws.engine.run import run_engine
from gimbal_ws.recording import chunks
from gimbal_ws.recording.writer import RunWriter
from gimbal_ws.rundata import load as loader
from gimbal_ws.rundata.load import load_traces
from gimbal_ws.rundata.runconfig import from_scenario
from gimbal_ws.scenario.loader import SCENARIO_DIR, load_scenario


def _config(name: str, loop: str, duration: float = 0.6, split: bool = False):
    cfg = from_scenario(load_scenario(SCENARIO_DIR / f"{name}.yaml"), loop, split_controllers=split)
    return dataclasses.replace(cfg, duration=duration)


@pytest.mark.parametrize(
    ("name", "loop", "split"),
    [("test1_S3", "cascade", False), ("tracking_a2", "traditional", False), ("test2_a4", "cascade", True)],
)
def test_traces_in_memory_equal_the_recording(tmp_path, name, loop, split):
    cfg = _config(name, loop, split=split)
    traces = run_engine(cfg, record=tmp_path / "bag")
    loaded = load_traces(tmp_path / "bag")
    for field, arr in traces.arrays().items():
        np.testing.assert_array_equal(getattr(loaded, field), arr, err_msg=field)
    assert np.isfinite(traces.motor_current).all()  # recorded on /gimbal/motor/current
    assert compute_metrics(loaded) == compute_metrics(traces)


def test_bulk_reader_equals_one_by_one(tmp_path, monkeypatch):
    """The loader's bulk path (a channel's messages through the message indexes at once) and its
    message-by-message path give the same traces."""
    run_engine(_config("test2_a4", "cascade", split=True), record=tmp_path / "bag")
    fast = load_traces(tmp_path / "bag")
    monkeypatch.setattr(loader, "indexed_per_message", lambda reader: False)
    slow = load_traces(tmp_path / "bag")
    for field, arr in fast.arrays().items():
        np.testing.assert_array_equal(getattr(slow, field), arr, err_msg=field)


def test_a_damaged_chunk_is_a_clear_error_and_threads_decode_as_one(tmp_path, monkeypatch):
    """The loader decompresses a batch's chunks on threads (fastdecode.DECOMPRESS_THREADS): the
    same traces as on none; a chunk whose zstd frame is damaged is a UserError naming the file, not
    a traceback."""
    from gimbal_ws.common.errors import UserError
    from gimbal_ws.recording import fastdecode

    bag = tmp_path / "bag"
    run_engine(_config("test1_S3", "cascade"), record=bag)
    threaded = load_traces(bag)
    monkeypatch.setattr(fastdecode, "DECOMPRESS_THREADS", 0)
    alone = load_traces(bag)
    for field, arr in threaded.arrays().items():
        np.testing.assert_array_equal(getattr(alone, field), arr, err_msg=field)
    mcap_file = bag / "bag_0.mcap"
    with mcap_file.open("rb") as f:
        first = min(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    data = bytearray(mcap_file.read_bytes())
    frame = first.chunk_start_offset + first.chunk_length - first.compressed_size
    data[frame : frame + 4] = bytes(4)  # the frame's magic number
    mcap_file.write_bytes(bytes(data))
    with pytest.raises(UserError, match="bag_0.mcap"):
        load_traces(bag)


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("chunk_bytes", [700, 4096, 256 * 1024])
def test_write_block_equals_message_by_message(tmp_path, monkeypatch, chunk_bytes, threads):
    """Same file bytes as ``write`` per message (chunk boundaries mid-step included), with a topic
    carried by two streams, and messages written one by one before, between and after two blocks
    (the first block's chunks still compressing as the writer goes on: chunks.ChunkPipeline), its
    chunks compressed on one thread or on two."""
    monkeypatch.setattr(chunks, "COMPRESS_THREADS", threads)
    topics = ["/clock", "/gimbal/joint_states", "/gimbal/motor/voltage", "/gimbal/motor/voltage"]
    types = {"/clock": "rosgraph_msgs/msg/Clock"}
    rng = np.random.default_rng(7)
    payloads = [rng.integers(0, 256, (400, n), dtype=np.uint8) for n in (12, 100, 57, 57)]
    logs = np.arange(400, dtype=np.int64) * 1000 + 5

    def write(bulk: bool) -> bytes:
        bag = tmp_path / ("bulk" if bulk else "single") / "run"
        w = RunWriter(bag, {"run": {"scenario": "s"}}, chunk_bytes=chunk_bytes, flush_interval_s=1e9)
        for t in dict.fromkeys(topics):
            w.add_topic(t, types.get(t, "sensor_msgs/msg/JointState"))
        w.write("/clock", bytes(12), 1, 1)
        for block in (slice(0, 250), slice(250, 400)):
            if bulk:
                w.write_block(topics, [p[block] for p in payloads], logs[block])
            else:
                for k in range(block.start, block.stop):
                    for t, p in zip(topics, payloads, strict=True):
                        w.write(t, p[k].tobytes(), int(logs[k]), int(logs[k]))
            w.write("/clock", bytes(12), 10**7 + block.start, 10**7 + block.start)
        w.close()
        return (bag / "run_0.mcap").read_bytes()

    single, bulk = write(False), write(True)
    assert bulk == single
    with (tmp_path / "bulk" / "run" / "run_0.mcap").open("rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) == 1 + 4 * 400 + 2


def _one_by_one(self, topics, payloads, log_times) -> None:
    """``RunWriter.write_block`` as its docstring defines it: ``write`` per message (which derives
    /tf from each joint-state message as it is written)."""
    for k, t_ns in enumerate(np.asarray(log_times).tolist()):
        for topic, payload in zip(topics, payloads, strict=True):
            self.write(topic, payload[k].tobytes(), t_ns, t_ns)


@pytest.mark.parametrize("slab_steps", [None, 311])
def test_engine_recording_with_bulk_tf_equals_message_by_message(tmp_path, monkeypatch, slab_steps):
    """A real run's recording (/tf derived from the joint states a block at a time; the run in one
    slab, or in slabs of 311 steps, each a block) has the file bytes of the same run written message
    by message, /tf derived per message: every chunk, index and /tf quaternion bit (chunks closed by
    size only: the wall-time flush is off in both)."""
    from gimbal_ws.engine import run as engine_run

    cfg = _config("test1_S3", "cascade", duration=1.5)
    if slab_steps is not None:
        monkeypatch.setattr(engine_run, "SLAB_STEPS", slab_steps)
    init = RunWriter.__init__

    def no_wall_time_flush(self, *args, **kwargs) -> None:  # message by message takes seconds
        init(self, *args, **kwargs, flush_interval_s=1e9)

    monkeypatch.setattr(RunWriter, "__init__", no_wall_time_flush)
    run_engine(cfg, record=tmp_path / "bulk" / "run")
    monkeypatch.setattr(RunWriter, "write_block", _one_by_one)
    run_engine(cfg, record=tmp_path / "single" / "run")
    bulk, single = (tmp_path / d / "run" / "run_0.mcap" for d in ("bulk", "single"))
    assert bulk.read_bytes() == single.read_bytes()
    with bulk.open("rb") as f:
        summary = make_reader(f).get_summary()
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    assert counts["/tf"] == counts["/gimbal/joint_states"] == cfg.n_steps
    assert len(summary.chunk_indexes) > 3  # chunk boundaries fall at many places in the steps


def _joint_state_rows(n: int, seed: int) -> np.ndarray:
    from gimbal_common.ros import wire

    rng = np.random.default_rng(seed)
    angles = rng.uniform(-4.0, 4.0, (n, 2))
    rows = [wire.joint_states(1000 * k + 5, tuple(a), (0.1, -0.2), (0.0, 0.0)) for k, a in enumerate(angles)]
    return np.frombuffer(b"".join(rows), dtype=np.uint8).reshape(n, -1).copy()


@pytest.mark.parametrize("chunk_bytes", [700, 4096, 256 * 1024])
@pytest.mark.parametrize("joint_states", ["decodable", "one_odd_row"])
def test_write_block_derives_tf_as_message_by_message(tmp_path, chunk_bytes, joint_states):
    """With derive_tf: the same file bytes as per-message ``write`` (chunks closing between a joint
    state and its /tf included); a block whose joint states are not all of one layout (a row with a
    padding byte set, which the per-message decoder ignores) is derived message by message."""
    topics = ["/clock", "/gimbal/joint_states", "/gimbal/motor/voltage"]
    types = {"/clock": "rosgraph_msgs/msg/Clock"}
    rng = np.random.default_rng(3)
    n = 300
    js = _joint_state_rows(n, seed=11)
    if joint_states == "one_odd_row":
        js[n // 2, 17] = 0x5A  # a padding byte after the frame id: decodes, but another layout
    payloads = [
        rng.integers(0, 256, (n, 12), dtype=np.uint8),
        js,
        rng.integers(0, 256, (n, 57), dtype=np.uint8),
    ]
    logs = np.arange(n, dtype=np.int64) * 1000 + 7

    def write(bulk: bool) -> bytes:
        bag = tmp_path / ("bulk" if bulk else "single") / "run"
        w = RunWriter(
            bag, {"run": {"scenario": "s"}}, chunk_bytes=chunk_bytes, flush_interval_s=1e9, derive_tf=True
        )
        for t in topics:
            w.add_topic(t, types.get(t, "sensor_msgs/msg/JointState"))
        (w.write_block if bulk else lambda *a: _one_by_one(w, *a))(topics, payloads, logs)
        w.close()
        return (bag / "run_0.mcap").read_bytes()

    single, bulk = write(False), write(True)
    assert bulk == single
    with (tmp_path / "bulk" / "run" / "run_0.mcap").open("rb") as f:
        tf_count = sum(1 for _s, c, _m in make_reader(f).iter_messages(topics=["/tf"]) if c.topic == "/tf")
    assert tf_count == n
