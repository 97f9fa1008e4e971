"""Fast path of ``gimbal_ws.loader``: the Message records of an indexed MCAP read chunk by chunk
(the message payloads themselves are read by ``gimbal_common.ros.wire``, as the nodes read them).
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.records import Chunk
from mcap.stream_reader import get_chunk_data_stream

_RECORD = struct.Struct("<BQ")  # opcode, length
_MESSAGE = struct.Struct("<HIQ")  # channel_id, sequence, log_time (publish_time follows)
_OP_MESSAGE = 0x05


def iter_chunk_messages(reader: Any, channel_ids: set[int]) -> Iterator[tuple[int, int, bytes]]:
    """``(channel_id, log_time, data)`` of every Message record of ``channel_ids`` in an indexed MCAP,
    chunk by chunk in file order, records in chunk order (mcap's reader parses each record field by
    field in Python, ~15 µs a message; this unpacks the header of each with one struct call).
    ``reader`` is an ``mcap.reader.SeekingReader``; a file without chunk indexes yields nothing
    (callers check ``has_chunk_index`` first)."""
    summary = reader.get_summary()
    stream = reader._stream  # noqa: SLF001 - the file the reader seeks in
    for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        if channel_ids.isdisjoint(index.message_index_offsets):
            continue
        stream.seek(index.chunk_start_offset + 1 + 8)
        chunk = Chunk.read(ReadDataStream(stream))
        body, size = get_chunk_data_stream(chunk, validate_crc=False)
        data = body.read(size)
        pos, end = 0, len(data)
        while pos < end:
            opcode, length = _RECORD.unpack_from(data, pos)
            pos += 9
            if opcode == _OP_MESSAGE:
                channel, _seq, log_time = _MESSAGE.unpack_from(data, pos)
                if channel in channel_ids:
                    yield channel, log_time, data[pos + 22 : pos + length]
            pos += length
        if pos != end:
            raise struct.error("MCAP chunk: a record runs past the end of the chunk")


def has_chunk_index(reader: Any) -> bool:
    summary = reader.get_summary()
    return summary is not None and len(summary.chunk_indexes) > 0
