"""The engine's recording is its traces: what ``run_engine`` returns in memory (and the batch's
metrics use) equals what ``load_traces`` reads back from the bag it wrote, every field, bit for bit.
The bulk writer and reader give what the message-by-message paths give."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from mcap.reader import make_reader

from gimbal_ws import loader
from gimbal_ws.engine import run_engine
from gimbal_ws.loader import load_traces
from gimbal_ws.metrics import compute_metrics
from gimbal_ws.recording.writer import RunWriter
from gimbal_ws.runconfig import from_scenario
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


@pytest.mark.parametrize("chunk_bytes", [700, 4096, 256 * 1024])
def test_write_block_equals_message_by_message(tmp_path, chunk_bytes):
    """Same file bytes as ``write`` per message (chunk boundaries mid-step included), with a topic
    carried by two streams, and messages written one by one before and after the block."""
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
        if bulk:
            w.write_block(topics, payloads, logs)
        else:
            for k in range(len(logs)):
                for t, p in zip(topics, payloads, strict=True):
                    w.write(t, p[k].tobytes(), int(logs[k]), int(logs[k]))
        w.write("/clock", bytes(12), 10**7, 10**7)
        w.close()
        return (bag / "run_0.mcap").read_bytes()

    single, bulk = write(False), write(True)
    assert bulk == single
    with (tmp_path / "bulk" / "run" / "run_0.mcap").open("rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) == 1 + 4 * 400 + 1
