"""MCAP chunks written straight from a block of Message records: the bytes ``mcap.writer.Writer``
writes for the same messages (its Chunk record, then the chunk's MessageIndex records, its
ChunkIndex and statistics kept for the summary), without copying each chunk through the writer's
record builders or packing its index one entry at a time.

``RunWriter.write_block`` hands over the chunks that start on an empty chunk builder and that it
closes within the block; a chunk shared with messages written one at a time goes through
``mcap.writer`` as before (tests/test_engine_recording.py: the file bytes equal ``write`` per
message, chunk boundaries anywhere in a step).

A block's chunks are compressed (and their CRCs computed) on COMPRESS_THREADS threads, in order:
zstandard and zlib let go of the GIL for it, each chunk is compressed alone as before (the same
bytes), and the file is written chunk after chunk as they come (compression was half of writing
a recording: 0.16 s of a 20 s run's 0.41 s). ``ChunkPipeline`` lets them compress while its writer
goes on (the engine encodes its next block of steps meanwhile) and writes them before the writer
writes anything else: a block's chunks reach the file at the writer's next write, flush or close.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, BinaryIO

import numpy as np
from mcap.opcode import Opcode
from mcap.records import ChunkIndex

MESSAGE_OVERHEAD = 31  # bytes of a Message record besides its data: opcode, length, channel .. publish time
# A Message record's fields before its data (little endian, packed): what the writer lays out
# (RunWriter.write_block) and the loader reads (gimbal_ws.recording.fastdecode)
MESSAGE_HEAD = np.dtype(
    {
        "names": ["opcode", "length", "channel", "sequence", "log_time", "publish_time"],
        "formats": ["u1", "<u8", "<u2", "<u4", "<u8", "<u8"],
        "offsets": [0, 1, 9, 11, 15, 23],
        "itemsize": MESSAGE_OVERHEAD,
    }
)
_INDEX_HEAD = struct.Struct("<BQHI")  # MessageIndex: opcode, record length, channel, entries' bytes
COMPRESS_THREADS = min(4, os.cpu_count() or 1)


def _chunk_head(compression: bytes, start: int, end: int, size: int, crc: int, stored: int) -> bytes:
    """A Chunk record's bytes before its (compressed) records (mcap.records.Chunk.write)."""
    length = 8 + 8 + 8 + 4 + 4 + len(compression) + 8 + stored
    head = struct.pack("<BQQQQI", Opcode.CHUNK, length, start, end, size, crc)
    return head + struct.pack("<I", len(compression)) + compression + struct.pack("<Q", stored)


def message_indexes(
    channels: np.ndarray, logs: np.ndarray, starts: np.ndarray, bounds: list[tuple[int, int]], period: int
) -> list[tuple[list[int], list[bytes]]]:
    """Per chunk of ``bounds`` (first, last message, contiguous), its MessageIndex records: per
    channel, in the order of its first message in the chunk, the (log time, offset in the chunk) of
    its messages in order (mcap.records.MessageIndex.write). Returns (channel ids, record bytes) per
    chunk. ``channels`` repeats with ``period`` (write_block's streams, step after step): the
    channels of a chunk are those of its first ``period`` messages."""
    first, last = bounds[0][0], bounds[-1][1]
    sel = slice(first, last + 1)
    ch = channels[sel]
    width = int(ch.max()) + 1
    heads = np.array([a for a, _ in bounds], dtype=np.int64)
    lengths = np.array([b - a + 1 for a, b in bounds], dtype=np.int64)
    chunk_of = np.repeat(np.arange(len(bounds)), lengths)
    rank = np.zeros((len(bounds), width), dtype=np.int64)
    orders = []
    for i, (a, b) in enumerate(bounds):
        order = list(dict.fromkeys(channels[a : a + min(period, b - a + 1)].tolist()))
        rank[i, order] = np.arange(len(order))
        orders.append(order)
    # one stable sort: chunk after chunk, a chunk's channels in index order, messages in order
    key = chunk_of * width + rank[chunk_of, ch]
    sort = np.argsort(key.astype(np.int16) if key.max() < 2**15 else key, kind="stable")  # radix
    pairs = np.empty((ch.size, 2), dtype="<u8")
    pairs[:, 0] = logs[sel][sort]
    pairs[:, 1] = (starts[sel] - starts[heads][chunk_of])[sort]
    data = pairs.tobytes()
    counts = np.bincount(key, minlength=len(bounds) * width).reshape(len(bounds), width).tolist()
    out, at = [], 0
    for order, row in zip(orders, counts, strict=True):
        records = []
        for r, cid in enumerate(order):
            n = 16 * row[r]
            records.append(_INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + n, cid, n) + data[at : at + n])
            at += n
        out.append((order, records))
    return out


class ChunkPipeline:
    """The chunks of a writer's blocks, written to ``stream`` in the order given: compressed with
    ``compress`` (on COMPRESS_THREADS threads, one pool for the writer's life) while the writer goes
    on, and written by ``settle``, which the writer calls before it writes anything else to the
    stream. The chunk indexes go to ``chunk_indices`` and the counts to ``statistics`` (the mcap
    writer's own, for its summary), as its chunk finalizing does; the stream is flushed after each
    chunk written (a killed writer keeps every chunk written; those of its last block not yet
    settled are lost with it, as its open chunk is). A chunk the writer closed itself (``add``: its
    open chunk, closed within a block) is compressed with the next block's chunks."""

    def __init__(
        self,
        stream: BinaryIO,
        compress: Callable[[Any], bytes],
        compression: str,
        chunk_indices: list[ChunkIndex],
        statistics: Any,
    ) -> None:
        self._stream = stream
        self._compress = compress
        self._compression = compression
        self._chunk_indices = chunk_indices
        self._statistics = statistics
        self._pool: ThreadPoolExecutor | None = None
        # per chunk, in file order: (records to compress, message log times, channel ids, index records)
        self._added: list[tuple[Any, np.ndarray, list[int], list[bytes]]] = []
        self._pending: list[tuple] = []  # per chunk started: what settle writes, and its compression

    def add(self, records: bytes, start: int, end: int, ids: list[int], index_records: list[bytes]) -> None:
        """One chunk: its Message (and other) records, its messages logged from ``start`` to
        ``end``, its MessageIndex records (of channels ``ids``); compressed with the next block
        (``submit``) or by ``settle``."""
        self._added.append((records, np.array([start, end], dtype=np.int64), ids, index_records))

    def submit(
        self,
        flat: np.ndarray,
        starts: np.ndarray,
        ends: np.ndarray,
        channels: np.ndarray,
        logs: np.ndarray,
        bounds: list[tuple[int, int]],
        period: int,
    ) -> None:
        """One chunk per (first, last) of ``bounds`` (message positions, inclusive, one run):
        ``flat`` the Message records (left unchanged until settled), message i at
        ``flat[starts[i]:ends[i]]`` on ``channels[i]`` (repeating with ``period``, see
        message_indexes) logged at ``logs[i]``. The blocks submitted before are written first."""
        self._write(self._pending)
        chunks = self._added
        self._added = []
        for first, last in bounds:
            chunks.append((memoryview(flat[int(starts[first]) : int(ends[last])]), logs[first : last + 1]))
        results = self._start([c[0] for c in chunks])
        indexes = message_indexes(channels, logs, starts, bounds, period)  # while the chunks compress
        indexes = [(c[2], c[3]) for c in chunks[: len(chunks) - len(indexes)]] + indexes
        self._pending = [
            (c[0], c[1], ids, records, result)
            for c, (ids, records), result in zip(chunks, indexes, results, strict=True)
        ]

    def _start(self, data: list[Any]) -> list[Future]:
        """The compressed records and CRC32 of each of ``data``: on the threads when more than one."""

        def packed(records: Any) -> tuple[bytes, int]:
            return self._compress(records), zlib.crc32(records)

        if COMPRESS_THREADS > 1 and len(data) > 1:
            if self._pool is None:
                self._pool = ThreadPoolExecutor(COMPRESS_THREADS, "mcap-chunk")
            return [self._pool.submit(packed, d) for d in data]
        results = [Future() for _ in data]
        for fut, d in zip(results, data, strict=True):
            fut.set_result(packed(d))
        return results

    def settle(self) -> None:
        """Write every chunk submitted or added (waiting for its compression) in order."""
        pending, self._pending = self._pending, []
        added, self._added = self._added, []
        self._write(pending)
        results = self._start([c[0] for c in added])
        self._write([(*c, result) for c, result in zip(added, results, strict=True)])

    def _write(self, chunks: list[tuple]) -> None:
        name = self._compression.encode()
        for records, logs, ids, index_records, result in chunks:
            data, crc = result.result()
            _write_chunk(self._stream, name, logs, len(records), data, crc, ids, index_records,
                         self._chunk_indices, self._compression)  # fmt: skip
            self._statistics.chunk_count += 1
        chunks.clear()

    def close(self) -> None:
        """Settle, and end the compression threads."""
        try:
            self.settle()
        finally:
            if self._pool is not None:
                self._pool.shutdown(wait=True, cancel_futures=True)
                self._pool = None


class _PackedChunkIndex(ChunkIndex):
    """A ChunkIndex written in one piece: the bytes ``ChunkIndex.write`` writes field by field
    (~30 calls of the record builder each: the summary of a 20 s run holds 131)."""

    def write(self, stream: Any) -> None:
        offsets = self.message_index_offsets
        name = self.compression.encode()
        body = struct.pack(
            f"<QQQQI{'HQ' * len(offsets)}QI{len(name)}sQQ",
            self.message_start_time, self.message_end_time, self.chunk_start_offset, self.chunk_length,
            10 * len(offsets), *(v for pair in offsets.items() for v in pair), self.message_index_length,
            len(name), name, self.compressed_size, self.uncompressed_size,
        )  # fmt: skip
        stream.start_record(Opcode.CHUNK_INDEX)
        stream.write(body)
        stream.finish_record()


def _write_chunk(
    stream: BinaryIO,
    name: bytes,
    logs: np.ndarray,
    size: int,
    data: bytes,
    crc: int,
    ids: list[int],
    index_records: list[bytes],
    chunk_indices: list[ChunkIndex],
    compression: str,
) -> None:
    """One chunk of write_chunks: its Chunk record (``data`` the compressed records, ``size`` bytes
    uncompressed, CRC32 ``crc``, messages logged at ``logs``), then its MessageIndex records; its
    ChunkIndex appended to ``chunk_indices``."""
    lo, hi = int(logs.min()), int(logs.max())
    head = _chunk_head(name, lo, hi, size, crc, len(data))
    chunk_start = stream.tell()
    stream.write(head)
    stream.write(data)
    index_start = chunk_start + len(head) + len(data)
    offsets, at = {}, index_start
    for cid, rec in zip(ids, index_records, strict=True):
        offsets[cid] = at
        at += len(rec)
    stream.write(b"".join(index_records))
    stream.flush()
    chunk_indices.append(
        _PackedChunkIndex(
            message_start_time=lo,
            message_end_time=hi,
            chunk_start_offset=chunk_start,
            chunk_length=len(head) + len(data),
            message_index_offsets=offsets,
            message_index_length=at - index_start,
            compression=compression,
            compressed_size=len(data),
            uncompressed_size=size,
        )
    )
