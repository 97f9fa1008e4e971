"""Write one run as a rosbag2 bag directory: ``<dir>/<dir name>_0.mcap`` plus ``metadata.yaml``.

Used by the recorder node (raw CDR as received) and by the in-process engine (ROS messages).
Format: MCAP profile ``ros2``; schemas ``ros2msg`` with complete definitions; channels ``cdr`` with
``offered_qos_profiles`` and ``topic_type_hash`` metadata; the ``rosbag2`` metadata record with the
serialized bag info; zstd-compressed chunks. A chunk is closed when it holds CHUNK_BYTES of
uncompressed records or FLUSH_INTERVAL_S of wall time has passed, and is then flushed to the OS, so
a killed writer loses at most its last open chunk (a streaming reader reads everything before it).
"""

from __future__ import annotations

import functools
import platform
import struct
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import mcap.writer
import numpy as np
from gimbal_common.ros.ports import DERIVED
from gimbal_common.ros.topics import JOINT_STATES, TF
from gimbal_common.ros.wire import stamp_ns
from gimbal_common.timebase import NS_PER_S
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from gimbal_ws.recording import cdr, msgdefs
from gimbal_ws.recording.bag import ROS_DISTRO, BagInfo, TopicInfo
from gimbal_ws.recording.chunks import MESSAGE_HEAD, MESSAGE_OVERHEAD, ChunkPipeline
from gimbal_ws.recording.qos import LOOP_QOS, Qos, qos_yaml
from gimbal_ws.recording.qos import derived as derived_qos

CHUNK_BYTES = 256 * 1024  # ~200 control steps of the full gimbal graph per chunk
FLUSH_INTERVAL_S = 1.0
_VERSION_PACKAGES = (
    "gimbal_ws",
    "gimbal_common",
    "gimbal_plant",
    "gimbal_sensors",
    "gimbal_control",
    "rclpy",
    "mcap",
    "numpy",
)


class _PackedIndex(MessageIndex):
    """A chunk's MessageIndex whose entries are (log_time, offset) tuples appended one message at a
    time (mcap's ChunkBuilder) or packed ``<u8`` pairs appended a block at a time (write_block);
    written as MessageIndex.write writes them."""

    def write(self, stream: Any) -> None:
        data = b"".join(r if isinstance(r, bytes) else _PAIR.pack(*r) for r in self.records)
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write2(self.channel_id)
        stream.write4(len(data))
        stream.write(data)
        stream.finish_record()


ZSTD_LEVEL = 1  # the chunks' compression level (zstd; the recording contract names no level)


class _ChunkZstd:
    """What ``mcap.writer`` compresses each chunk with (its module's ``zstandard``): zstd level
    ZSTD_LEVEL instead of zstandard's default 3. On a recording's chunks (a 20 s run: 34 MB in 131
    chunks) level 1 takes half the time of level 3 for the same size (4.31 MB at both). Each thread
    compresses with one compressor of its own, made at its first chunk: ``zstandard.compress`` is
    ``ZstdCompressor(level).compress`` (the same bytes), which allocates a context for every chunk
    (~8 ms of a 20 s run's CPU); a compressor is not to be shared between threads."""

    zstandard = getattr(mcap.writer.zstandard, "zstandard", mcap.writer.zstandard)  # the module
    _mine = threading.local()

    @staticmethod
    def compress(data: Any) -> bytes:
        mine = _ChunkZstd._mine
        try:
            compressor = mine.compressor
        except AttributeError:
            compressor = mine.compressor = _ChunkZstd.zstandard.ZstdCompressor(level=ZSTD_LEVEL)
        return compressor.compress(data)


mcap.writer.zstandard = _ChunkZstd  # type: ignore[assignment] - mcap is pinned (requirements/*.lock)

_PAIR = struct.Struct("<QQ")
_AT_STAMP = -1  # stamped_sink's log and publish time: the message's header stamp (read in _drain)
_AT_STAMP_TF = -2  # the same, and a joint state whose /tf _drain derives


def _stamps(data: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The header stamps (ns) of the CDR messages starting at bytes ``at`` of ``data``, each in the
    byte order its encapsulation names (``wire.stamp_ns``)."""
    raw = data[at[:, None] + np.arange(4, 12)]  # sec, nanosec
    little = (data[at + 1] & 1).astype(bool)
    sec = np.where(little, raw[:, :4].copy().view("<i4")[:, 0], raw[:, :4].copy().view(">i4")[:, 0])
    nanosec = np.where(little, raw[:, 4:].copy().view("<u4")[:, 0], raw[:, 4:].copy().view(">u4")[:, 0])
    return sec.astype(np.int64) * NS_PER_S + nanosec.astype(np.int64)


def _in_order_of_first(channels: np.ndarray) -> list[int]:
    """The distinct ids of ``channels`` (non-negative integers) in the order of their first
    appearance; np.unique is not used for it, it imports numpy.ma (~5 ms of an engine command)."""
    present = np.flatnonzero(np.bincount(channels)).tolist()
    return sorted(present, key=lambda c: int(np.argmax(channels == c)))


def software_versions() -> dict[str, str]:
    """Versions of the Python and the packages that produce a run (MCAP metadata ``versions``)."""
    return dict(_software_versions())


@functools.cache
def _software_versions() -> dict[str, str]:  # a process's packages do not change (0.05 s a lookup)
    out = {"python": platform.python_version(), "ros_distro": ROS_DISTRO}
    for pkg in _VERSION_PACKAGES:
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            continue
    return out


def check_metadata(name: str, data: Mapping[str, str]) -> None:
    """TypeError unless every key and value of metadata record ``name`` is a str."""
    bad = [k for k, v in data.items() if not isinstance(k, str) or not isinstance(v, str)]
    if bad:
        raise TypeError(f"metadata {name!r}: keys and values must be str (offending keys: {bad})")


def ros_type_name(msg: Any) -> str:
    """``pkg/msg/Type`` of an rclpy message instance."""
    cls = type(msg)
    pkg, ns = cls.__module__.split(".")[:2]
    return f"{pkg}/{ns}/{cls.__name__}"


class RunWriter:
    """A rosbag2-compatible MCAP bag for one run.

    ``metadata`` maps MCAP metadata record names (e.g. ``run``, ``scenario``, ``parameters``) to
    string dictionaries; a ``versions`` record is added unless given. Times are nanoseconds of
    simulation time.
    """

    def __init__(
        self,
        path: Path,
        metadata: Mapping[str, Mapping[str, str]] | None = None,
        *,
        chunk_bytes: int = CHUNK_BYTES,
        flush_interval_s: float = FLUSH_INTERVAL_S,
        derive_tf: bool = False,
    ) -> None:
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.path / f"{self.path.name}_0.mcap"
        for existing in (self.mcap_path, self.path / "metadata.yaml"):
            if existing.exists():
                raise FileExistsError(f"{existing} exists: a bag directory holds one run")
        self._file = open(self.mcap_path, "wb")  # noqa: SIM115 (closed in close())
        # Chunks are closed by this class (size or time), never by the mcap writer itself.
        self._mcap = McapWriter(self._file, chunk_size=2**62, compression=CompressionType.ZSTD)
        self._mcap.start(profile="ros2", library=f"gimbal_ws {software_versions().get('gimbal_ws', '')}")
        self._info = BagInfo(file_name=self.mcap_path.name)
        self._channels: dict[str, int] = {}
        self._channel_info: dict[int, TopicInfo] = {}  # channel id -> its topic's info (counts)
        self._schemas: dict[str, int] = {}
        self._chunk_bytes = chunk_bytes
        self._flush_interval = flush_interval_s
        self._pending = 0
        self._last_flush = time.monotonic()
        self._queue: list[bytes] = []  # the data of the messages written since the last _drain
        # their (channel, log time, publish time); times < 0: the header stamp's (stamped_sink)
        self._queue_meta: list[tuple[int, int, int]] = []
        self._closed = False
        # write_block's chunks (written before anything else reaches the file: _settle)
        self._chunks = ChunkPipeline(
            self._file, _ChunkZstd.compress, "zstd",
            self._mcap._Writer__chunk_indices, self._mcap._Writer__statistics,  # noqa: SLF001
        )  # fmt: skip
        records = {k: dict(v) for k, v in (metadata or {}).items()}
        # /tf, /tf_static and /robot_description written with the joint states (gimbal_ws.recording.tf)
        self._tf = None
        self._tf_bytes = 0  # a /tf record's bytes and a record's head, once the first /tf is written
        if derive_tf:
            from gimbal_ws.recording.tf import TfDeriver, urdf_from_metadata

            self._tf = TfDeriver(urdf_from_metadata(records))
        records.setdefault("versions", software_versions())
        for name, data in records.items():
            self.add_metadata(name, data)

    # -- setup ---------------------------------------------------------------------------------
    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """An MCAP metadata record (string keys and values)."""
        check_metadata(name, data)
        self._drain()
        self._chunks.settle()
        self._mcap.add_metadata(name, dict(data))

    def add_topic(self, topic: str, type_name: str, qos: Qos | list[Qos] | None = None) -> None:
        """Register a topic (idempotent); ``qos`` is what its publishers offer (default LOOP_QOS)."""
        if topic in self._channels:
            return
        self._drain()  # schema and channel records follow the messages written so far
        full = msgdefs.normalize_type(type_name)
        schema_id = self._schemas.get(full)
        if schema_id is None:
            schema_id = self._mcap.register_schema(full, "ros2msg", msgdefs.full_definition(full).encode())
            self._schemas[full] = schema_id
        profiles = [LOOP_QOS] if qos is None else ([qos] if isinstance(qos, Qos) else list(qos))
        digest = msgdefs.type_hash(full)
        self._channels[topic] = self._mcap.register_channel(
            topic=topic,
            message_encoding="cdr",
            schema_id=schema_id,
            metadata={"offered_qos_profiles": qos_yaml(profiles), "topic_type_hash": digest},
        )
        self._info.topics[topic] = self._channel_info[self._channels[topic]] = TopicInfo(
            topic, full, digest, profiles
        )

    @property
    def topics(self) -> dict[str, str]:
        return {name: t.type for name, t in self._info.topics.items()}

    def has_topic(self, topic: str) -> bool:
        """``topic in self.topics`` without building the mapping (the recorder asks per message)."""
        return topic in self._channels

    # -- data ----------------------------------------------------------------------------------
    def write(self, topic: str, cdr: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Append one serialized (CDR) message of a registered topic."""
        if self._closed:
            raise RuntimeError(f"{self.mcap_path} is closed")
        channel = self._channels.get(topic)
        if channel is None:
            raise KeyError(f"topic {topic!r} not registered: call add_topic first")
        # Queued as it came; its Message record (sequence number, header) is made with the others
        # of the batch when they move into the open chunk (_drain).
        data = cdr if type(cdr) is bytes else bytes(cdr)
        publish = log_time_ns if publish_time_ns is None else publish_time_ns
        if not (0 <= log_time_ns < 2**63 and 0 <= publish < 2**63):
            raise ValueError(f"{self.mcap_path}: a message's log or publish time: {log_time_ns}, {publish}")
        self._queue.append(data)
        self._queue_meta.append((channel, log_time_ns, publish))
        self._pending += len(data) + MESSAGE_OVERHEAD
        if self._pending >= self._chunk_bytes or time.monotonic() - self._last_flush >= self._flush_interval:
            self.flush()
        if self._tf is not None and topic == JOINT_STATES:
            # after the joint states, as if published right after them (write_block does the same)
            for derived, data, t_ns in self._tf.on_joint_states(cdr):
                if derived not in self._channels:  # (derived_qos builds a profile: once per topic)
                    self.add_topic(derived, DERIVED[derived].type, derived_qos(derived))
                self.write(derived, data, t_ns, t_ns)
                if derived == TF:  # what a joint state's /tf adds to its record (stamped_sink)
                    self._tf_bytes = len(data) + 2 * MESSAGE_OVERHEAD

    def stamped_sink(self, topic: str) -> Callable[[bytes], None]:
        """``sink(cdr)``: ``write(topic, cdr, t, t)`` with ``t`` the message's header stamp
        (``wire.stamp_ns``), for a publisher of this process (a composed graph's recorder), and
        nothing once the bag is closed. One append per message: the stamps are read, and the
        joint states' /tf derived (``TfDeriver.on_joint_state_rows``), for the whole batch as it
        moves into the chunk (``_drain``); the chunk's age is left to ``maybe_flush`` (the
        recorder's timer)."""
        if topic not in self._channels:
            raise KeyError(f"topic {topic!r} not registered: call add_topic first")
        queue, meta, chunk_bytes = self._queue, self._queue_meta, self._chunk_bytes
        channel = self._channels[topic]
        if self._tf is not None and topic == JOINT_STATES:
            write, entry = self.write, (channel, _AT_STAMP_TF, _AT_STAMP_TF)

            def sink_with_tf(data: bytes) -> None:
                if self._closed:
                    return
                if self._tf_bytes == 0:  # until the first /tf is out (and its topics registered)
                    t = stamp_ns(data)
                    write(topic, data, t, t)
                    return
                queue.append(data)
                meta.append(entry)
                self._pending += len(data) + self._tf_bytes
                if self._pending >= chunk_bytes:
                    self.flush()

            return sink_with_tf
        entry = (channel, _AT_STAMP, _AT_STAMP)

        def sink(data: bytes) -> None:
            if self._closed:
                return
            queue.append(data)
            meta.append(entry)
            self._pending += len(data) + MESSAGE_OVERHEAD
            if self._pending >= chunk_bytes:
                self.flush()

        return sink

    def write_block(
        self, topics: Sequence[str], payloads: Sequence[np.ndarray], log_times: np.ndarray
    ) -> None:
        """Append n steps of messages at once, with the bytes, order, sequence numbers and chunks of

            for k in range(n): for j, topic in enumerate(topics): write(topic, payloads[j][k], log_times[k])

        ``payloads[j]``: (n, L_j) uint8, row k = the CDR message of stream j at step k (a topic may
        appear more than once: e.g. one voltage message per controller); publish time = log time.
        With ``derive_tf``, each joint-state stream's /tf is derived for the whole block at once
        (``TfDeriver.on_joint_state_rows``) and written as a stream after it.
        Chunks close by size as ``write`` closes them (the wall-time flush does not apply: the block
        is written in one go). Every topic must be registered."""
        if self._closed:
            raise RuntimeError(f"{self.mcap_path} is closed")
        missing = [t for t in topics if t not in self._channels]
        if missing:
            raise KeyError(f"topics {missing} not registered: call add_topic first")
        log_times = np.asarray(log_times, dtype=np.int64)
        n = int(log_times.shape[0])
        logs = np.repeat(log_times.reshape(n, 1), len(topics), axis=1)
        if self._tf is not None and JOINT_STATES in topics:
            k = 0
            while k < n and not self._tf.started:  # the first /tf_static etc. register their topics
                self._write_step(topics, payloads, k, int(log_times[k]))
                k += 1
            streams = self._with_tf(topics, [p[k:] for p in payloads], logs[k:])
            if streams is None:  # not one layout throughout: message by message, as write derives
                for i in range(k, n):
                    self._write_step(topics, payloads, i, int(log_times[i]))
                return
            topics, payloads, logs = streams
        self._write_streams(topics, payloads, logs)

    def _write_step(self, topics: Sequence[str], payloads: Sequence[np.ndarray], k: int, t_ns: int) -> None:
        for topic, payload in zip(topics, payloads, strict=True):
            self.write(topic, payload[k].tobytes(), t_ns, t_ns)

    def _with_tf(
        self, topics: Sequence[str], payloads: Sequence[np.ndarray], logs: np.ndarray
    ) -> tuple[list[str], list[np.ndarray], np.ndarray] | None:
        """The streams with a /tf stream after each joint-state stream (stamped, and logged, at the
        joint states' header stamps, as ``write`` derives them); None: derive message by message."""
        if TF not in self._channels:
            return None
        out_topics: list[str] = []
        out_payloads: list[np.ndarray] = []
        columns: list[np.ndarray] = []
        for j, (topic, payload) in enumerate(zip(topics, payloads, strict=True)):
            out_topics.append(topic)
            out_payloads.append(payload)
            columns.append(logs[:, j])
            if topic == JOINT_STATES:
                derived = self._tf.on_joint_state_rows(payload)
                if derived is None:
                    return None
                stamps, rows = derived
                out_topics.append(TF)
                out_payloads.append(rows)
                columns.append(stamps)
        return out_topics, out_payloads, np.stack(columns, axis=1) if columns else logs

    def _write_streams(self, topics: Sequence[str], payloads: Sequence[np.ndarray], logs: np.ndarray) -> None:
        """``write_block`` for given log times: ``logs`` (n, m), message of stream j at step k logged at
        ``logs[k, j]``."""
        self._drain()
        logs = np.asarray(logs, dtype=np.uint64)
        n, m = int(logs.shape[0]), len(topics)
        if n == 0 or m == 0:
            return
        sizes = np.array([MESSAGE_OVERHEAD + p.shape[1] for p in payloads], dtype=np.int64)
        width = int(sizes.sum())
        records = np.empty((n, width), dtype=np.uint8)
        per_step = {t: topics.count(t) for t in topics}
        rank: dict[str, int] = {}
        off = 0
        steps = np.arange(n, dtype=np.uint64)
        for j, (topic, payload) in enumerate(zip(topics, payloads, strict=True)):
            if payload.shape[0] != n or payload.dtype != np.uint8:
                got = f"{payload.shape} {payload.dtype}"
                raise ValueError(f"payload {j} ({topic}): expected ({n}, L) uint8, got {got}")
            # the stream's record heads, a view into ``records`` (filled in place)
            head = np.ndarray((n,), dtype=MESSAGE_HEAD, buffer=records, offset=off, strides=(width,))
            head["opcode"] = Opcode.MESSAGE
            head["length"] = sizes[j] - 9
            head["channel"] = self._channels[topic]
            first = self._info.topics[topic].count + rank.get(topic, 0)
            head["sequence"] = first + per_step[topic] * steps
            head["log_time"] = logs[:, j]
            head["publish_time"] = logs[:, j]
            rank[topic] = rank.get(topic, 0) + 1
            records[:, off + MESSAGE_OVERHEAD : off + sizes[j]] = payload
            off += int(sizes[j])
        for topic, count in per_step.items():
            self._info.topics[topic].count += count * n
        lo, hi = int(logs.min()), int(logs.max())
        self._info.start_ns = lo if self._info.start_ns is None else min(lo, self._info.start_ns)
        self._info.end_ns = hi if self._info.end_ns is None else max(hi, self._info.end_ns)
        channels = np.tile(np.array([self._channels[t] for t in topics], dtype=np.int64), n)
        lengths = np.tile(sizes, n)
        ends = np.cumsum(lengths)  # byte end of each message in ``records``
        starts = ends - lengths
        flat_logs = logs.reshape(-1)
        flat = records.reshape(-1)
        builder = self._mcap._Writer__chunk_builder  # noqa: SLF001 - mcap is pinned (requirements.lock)
        direct: list[tuple[int, int]] = []  # chunks written straight to the file (chunks.py)
        first = 0
        while first < n * m:
            # Close the chunk after the message that brings it to chunk_bytes, as write() does.
            base = int(starts[first])
            last = int(np.searchsorted(ends, base + self._chunk_bytes - self._pending, side="left"))
            last = min(last, n * m - 1)
            closes = self._pending + int(ends[last]) - base >= self._chunk_bytes
            if closes and builder.count == 0:  # a chunk of the block's messages alone
                direct.append((first, last))
                first = last + 1
                continue
            self._write_direct(direct, flat, starts, ends, channels, flat_logs, m)
            sel = slice(first, last + 1)
            self._append_records(
                flat[base : int(ends[last])], channels[sel], flat_logs[sel], starts[sel] - base
            )
            self._pending += int(ends[last]) - base
            first = last + 1
            if self._pending >= self._chunk_bytes:
                self._close_open_chunk()
        self._write_direct(direct, flat, starts, ends, channels, flat_logs, m)

    def _close_open_chunk(self) -> None:
        """Close the open chunk within a block: its records, times and message indexes, as the mcap
        writer finalizes them, handed to the chunk pipeline (compressed with the block's next
        chunks, on its threads, and written in order); ``flush`` where the mcap writer holds
        records of its own to write first."""
        if self._mcap._Writer__record_builder.count:  # noqa: SLF001 - mcap is pinned (requirements.lock)
            self.flush()
            return
        builder = self._mcap._Writer__chunk_builder  # noqa: SLF001
        if builder.num_messages:
            ids, index_records = [], []
            for cid, index in builder.message_indices.items():  # mcap's order
                record = RecordBuilder()
                index.write(record)
                ids.append(cid)
                index_records.append(record.end())
            start, end = builder.message_start_time, builder.message_end_time
            self._chunks.add(builder.end(), start, end, ids, index_records)
            builder.reset()
        self._pending = 0
        self._last_flush = time.monotonic()

    def _write_direct(
        self, bounds: list[tuple[int, int]], flat, starts, ends, channels, logs, period
    ) -> None:
        """The chunks ``bounds`` (first, last message) of a block, handed to the chunk pipeline
        (chunks.ChunkPipeline: the bytes the mcap writer writes for them, its statistics updated as
        it would), which writes them before anything else reaches the file; empties ``bounds``.
        The open chunk must be empty."""
        if not bounds:
            return
        sel = slice(bounds[0][0], bounds[-1][1] + 1)
        self._count_messages(channels[sel], logs[sel])
        self._chunks.submit(flat, starts, ends, channels, logs, list(bounds), period)
        self._last_flush = time.monotonic()
        bounds.clear()

    def _count_messages(self, channels: np.ndarray, logs: np.ndarray) -> None:
        """The file's statistics for these messages, as ``mcap.writer.Writer.add_message`` counts them
        one at a time (channels first counted in the order of their first message)."""
        stats = self._mcap._Writer__statistics  # noqa: SLF001
        lo, hi = int(logs.min()), int(logs.max())
        stats.message_start_time = lo if stats.message_count == 0 else min(lo, stats.message_start_time)
        stats.message_end_time = max(hi, stats.message_end_time)
        stats.message_count += int(channels.size)
        counts = np.bincount(channels)
        present = np.flatnonzero(counts).tolist()
        known = stats.channel_message_counts
        new = sorted((c for c in present if c not in known), key=lambda c: int(np.argmax(channels == c)))
        for c in new + [c for c in present if c in known]:
            known[c] += int(counts[c])

    def _append_records(
        self, data: np.ndarray, channels: np.ndarray, logs: np.ndarray, offsets: np.ndarray
    ) -> None:
        """Message records (bytes ``data``; per message its channel, log time and offset in
        ``data``) into the open chunk, with the chunk's message indexes and the file's statistics
        updated as ``mcap.writer.Writer.add_message`` updates them one message at a time."""
        builder = self._mcap._Writer__chunk_builder  # noqa: SLF001 - mcap is pinned (requirements.lock)
        start = builder.count
        lo, hi = int(logs.min()), int(logs.max())
        builder.message_start_time = lo if builder.num_messages == 0 else min(lo, builder.message_start_time)
        builder.message_end_time = max(hi, builder.message_end_time)
        builder.num_messages += int(channels.size)
        self._count_messages(channels, logs)
        for cid in _in_order_of_first(channels):  # the chunk's index order
            mine = channels == cid
            pairs = np.empty((int(np.count_nonzero(mine)), 2), dtype="<u8")
            pairs[:, 0] = logs[mine]
            pairs[:, 1] = offsets[mine] + start
            index = builder.message_indices.get(cid)
            if not isinstance(index, _PackedIndex):
                index = _PackedIndex(cid, list(index.records) if index is not None else [])
                builder.message_indices[cid] = index
            index.records.append(pairs.tobytes())
        builder.record_writer.write(memoryview(data))

    def write_message(self, topic: str, msg: Any, t_ns: int, qos: Qos | None = None) -> None:
        """Serialize an rclpy message (exact wire CDR) and append it; registers the topic on first use."""
        if topic not in self._channels:
            self.add_topic(topic, ros_type_name(msg), qos)
        self.write(topic, cdr.serialize(msg, self._info.topics[topic].type), t_ns, t_ns)

    def _drain(self) -> None:
        """Move the queued messages into the open chunk as Message records, with their sequence
        numbers (per topic, in the order written) and the bag's counts and time range: what
        ``mcap``'s add_message does one message at a time (~10 µs each in Python), here for the
        whole batch in numpy: the stamps of ``stamped_sink``'s messages, their joint states' /tf
        (right after each), the records' heads; then one join of heads and data."""
        if not self._queue_meta:
            return
        queue, meta = list(self._queue), self._queue_meta  # (cleared in place: the sinks hold them)
        try:
            n = len(queue)
            sizes = np.fromiter(map(len, queue), dtype=np.int64, count=n)
            channels, logs, publish = (
                np.fromiter(column, dtype=np.int64, count=n) for column in zip(*meta, strict=True)
            )
        except OverflowError as exc:  # a time past 2**63-1 ns: the batch is not written
            raise ValueError(f"{self.mcap_path}: a message's log or publish time: {exc}") from None
        finally:
            self._queue.clear()
            meta.clear()
        stamped = logs < 0  # _AT_STAMP, _AT_STAMP_TF: logged and published at the header stamp
        marked = np.flatnonzero(logs == _AT_STAMP_TF) if self._tf is not None else ()
        if stamped.any():
            if int(sizes[stamped].min()) < 12:
                raise ValueError(f"{self.mcap_path}: a message too short for its header stamp")
            data = np.frombuffer(b"".join(queue), dtype=np.uint8)
            starts = np.cumsum(sizes) - sizes  # of each message's data in ``data``
            logs[stamped] = publish[stamped] = _stamps(data, starts[stamped])
            if len(marked):  # each joint state's /tf right after it
                extra = self._joint_tf(data, starts[marked], sizes[marked], marked)
                if extra is not None:
                    tf_data, tf_channels, tf_logs, after = extra
                    order = np.argsort(np.concatenate([2 * np.arange(n), 2 * after + 1]), kind="stable")
                    every = queue + tf_data
                    queue = [every[i] for i in order.tolist()]
                    tf_sizes = np.fromiter(map(len, tf_data), dtype=np.int64, count=len(tf_data))
                    sizes = np.concatenate([sizes, tf_sizes])[order]
                    channels = np.concatenate([channels, tf_channels])[order]
                    logs = np.concatenate([logs, tf_logs])[order]
                    publish = np.concatenate([publish, tf_logs])[order]
                    n = len(queue)
        if int(logs.min()) < 0:
            raise ValueError(f"{self.mcap_path}: a message's log or publish time: {int(logs.min())}")
        sequence = np.empty(n, dtype=np.int64)
        info = self._channel_info
        for cid in np.flatnonzero(np.bincount(channels)).tolist():  # (np.unique: _in_order_of_first)
            mine = channels == cid
            topic = info[cid]
            k = int(np.count_nonzero(mine))
            sequence[mine] = topic.count + np.arange(k, dtype=np.int64)
            topic.count += k
        head = np.empty(n, dtype=MESSAGE_HEAD)
        head["opcode"] = Opcode.MESSAGE
        head["length"] = sizes + (MESSAGE_OVERHEAD - 9)
        head["channel"] = channels
        head["sequence"] = sequence
        head["log_time"] = logs
        head["publish_time"] = publish
        heads = head.tobytes()
        parts: list[bytes] = [b""] * (2 * n)
        parts[0::2] = [
            heads[i : i + MESSAGE_OVERHEAD] for i in range(0, MESSAGE_OVERHEAD * n, MESSAGE_OVERHEAD)
        ]
        parts[1::2] = queue
        records = np.frombuffer(b"".join(parts), dtype=np.uint8)
        offsets = np.cumsum(sizes) - sizes + MESSAGE_OVERHEAD * np.arange(n, dtype=np.int64)  # records'
        lo, hi = int(logs.min()), int(logs.max())
        self._info.start_ns = lo if self._info.start_ns is None else min(lo, self._info.start_ns)
        self._info.end_ns = hi if self._info.end_ns is None else max(hi, self._info.end_ns)
        self._append_records(records, channels, logs, offsets)

    def _joint_tf(
        self, data: np.ndarray, starts: np.ndarray, sizes: np.ndarray, index: np.ndarray
    ) -> tuple[list[bytes], np.ndarray, np.ndarray, np.ndarray] | None:
        """The messages ``write`` derives from the joint states at ``starts`` of ``data`` (batch
        messages ``index``): their bytes, channels, stamps and the index of the joint state each
        follows; all at once when the joint states share one layout, else one by one. None:
        nothing derived."""
        derived = None
        if int(sizes.min()) == int(sizes.max()):
            rows = data[starts[:, None] + np.arange(int(sizes[0]))]
            derived = self._tf.on_joint_state_rows(rows)
        if derived is not None:
            stamps, tf_rows = derived
            m, length = tf_rows.shape
            block = tf_rows.tobytes()
            tf_data = [block[i : i + length] for i in range(0, m * length, length)]
            return tf_data, np.full(m, self._channels[TF], dtype=np.int64), stamps, index
        out: list[tuple[str, bytes, int]] = []
        after: list[int] = []
        for i, at, size in zip(index.tolist(), starts.tolist(), sizes.tolist(), strict=True):
            got = self._tf.on_joint_states(data[at : at + size].tobytes())
            out += got
            after += [i] * len(got)
        if not out:
            return None
        return (
            [d for _t, d, _s in out],
            np.array([self._channels[t] for t, _d, _s in out], dtype=np.int64),
            np.array([t_ns for _t, _d, t_ns in out], dtype=np.int64),
            np.array(after, dtype=np.int64),
        )

    def flush(self) -> None:
        """Close the open chunk and hand everything to the OS (survives a SIGKILL from here on)."""
        if self._closed:
            return
        self._drain()
        self._chunks.settle()  # write_block's chunks before the open one
        self._mcap.flush()
        self._pending = 0
        self._last_flush = time.monotonic()

    def maybe_flush(self) -> None:
        """Flush if the open chunk is older than the flush interval (call from an idle timer)."""
        if self._pending and time.monotonic() - self._last_flush >= self._flush_interval:
            self.flush()

    # -- finish --------------------------------------------------------------------------------
    def counts(self) -> dict[str, int]:
        self._drain()
        return {name: t.count for name, t in self._info.topics.items()}

    def close(self) -> dict[str, int]:
        """Write the rosbag2 record, summary and index, then ``metadata.yaml``; returns the counts."""
        if self._closed:
            return self.counts()
        self._drain()  # every message counted: the bag's texts are final, rendered while the last
        serialized, document = self._info.to_yaml(), self._info.metadata_yaml()  # chunks compress
        self._chunks.close()
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": serialized, "ROS_DISTRO": ROS_DISTRO})
        self._mcap.finish()
        self._file.flush()
        self._file.close()
        self._closed = True
        self._info.write_metadata_yaml(self.path, document)
        return self.counts()

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> RunWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
