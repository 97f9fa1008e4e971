"""Direct CDR decoding of the gimbal's fixed message types, for ``gimbal_ws.loader``.

The generic decoder (mcap_ros2, from the file's schemas) builds a full message object per message
(~100 µs); the loader needs a stamp and a few float64 fields. These functions read them with
``struct`` from little-endian XCDR1: a 4-byte encapsulation header (0x00 0x01 = CDR_LE), then fields
aligned to their size (at most 8) relative to the end of that header; strings and sequences are
uint32-length-prefixed (a string's length counts its NUL). Each returns ``None`` for anything else
(big-endian data), so the caller falls back to the generic decoder; a malformed buffer raises
``struct.error`` (or ``UnicodeDecodeError``), which the caller also answers with the generic path.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterator
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.records import Chunk
from mcap.stream_reader import get_chunk_data_stream

_LE = b"\x00\x01"
_HEAD = struct.Struct("<iII")  # stamp.sec, stamp.nanosec, frame_id length (at offset 4 + 0)
_U32 = struct.Struct("<I")
_F3 = struct.Struct("<3d")
_F6 = struct.Struct("<6d")

Decoded = tuple[Any, ...]


def _header(data: bytes) -> tuple[int, int] | None:
    """(stamp_ns, offset after std_msgs/Header) or None if not CDR_LE."""
    if data[:2] != _LE:
        return None
    sec, nsec, n = _HEAD.unpack_from(data, 4)
    return sec * 1_000_000_000 + nsec, 4 + 12 + n


def _at8(pos: int) -> int:
    """pos (absolute, header included) aligned to 8 relative to the CDR body at offset 4."""
    return 4 + ((pos - 4 + 7) & ~7)


def _at4(pos: int) -> int:
    return 4 + ((pos - 4 + 3) & ~3)


def clock(data: bytes) -> Decoded | None:
    """rosgraph_msgs/Clock -> (stamp_ns,)."""
    if data[:2] != _LE:
        return None
    sec, nsec = struct.unpack_from("<iI", data, 4)
    return (sec * 1_000_000_000 + nsec,)


def vector3_stamped(data: bytes) -> Decoded | None:
    """geometry_msgs/Vector3Stamped -> (stamp_ns, x, y, z)."""
    h = _header(data)
    if h is None:
        return None
    return (h[0], *_F3.unpack_from(data, _at8(h[1])))


def twist_or_accel_stamped(data: bytes) -> Decoded | None:
    """geometry_msgs/TwistStamped or AccelStamped -> (stamp_ns, linear x y z, angular x y z)."""
    h = _header(data)
    if h is None:
        return None
    return (h[0], *_F6.unpack_from(data, _at8(h[1])))


def imu(data: bytes) -> Decoded | None:
    """sensor_msgs/Imu -> (stamp_ns, angular_velocity x, y, z): after the quaternion (4 float64) and
    its 3x3 covariance (9 float64)."""
    h = _header(data)
    if h is None:
        return None
    return (h[0], *_F3.unpack_from(data, _at8(h[1]) + 13 * 8))


def _doubles(data: bytes, pos: int) -> tuple[tuple[float, ...], int]:
    (n,) = _U32.unpack_from(data, _at4(pos))
    pos = _at4(pos) + 4
    if n == 0:
        return (), pos
    start = _at8(pos)
    return struct.unpack_from(f"<{n}d", data, start), start + 8 * n


def joint_state(data: bytes) -> Decoded | None:
    """sensor_msgs/JointState -> (stamp_ns, names, position, velocity, effort)."""
    h = _header(data)
    if h is None:
        return None
    stamp, pos = h
    pos = _at4(pos)
    (count,) = _U32.unpack_from(data, pos)
    pos += 4
    names = []
    for _ in range(count):
        pos = _at4(pos)
        (n,) = _U32.unpack_from(data, pos)
        names.append(data[pos + 4 : pos + 3 + n].decode())  # n counts the NUL
        pos += 4 + n
    position, pos = _doubles(data, pos)
    velocity, pos = _doubles(data, pos)
    effort, pos = _doubles(data, pos)
    if pos > len(data):
        raise struct.error("JointState: sequences run past the end of the buffer")
    return stamp, names, position, velocity, effort


DECODERS: dict[str, Callable[[bytes], Decoded | None]] = {
    "rosgraph_msgs/msg/Clock": clock,
    "geometry_msgs/msg/Vector3Stamped": vector3_stamped,
    "geometry_msgs/msg/TwistStamped": twist_or_accel_stamped,
    "geometry_msgs/msg/AccelStamped": twist_or_accel_stamped,
    "sensor_msgs/msg/Imu": imu,
    "sensor_msgs/msg/JointState": joint_state,
}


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
