"""The graph's loop messages as CDR bytes: encoders the nodes publish, decoders their raw
subscriptions read, with ``struct`` only (no rclpy, no message objects).

Why: bench/ profiled the lockstep graph and found the nodes' CPU dominated by rclpy's conversion
between Python message objects and C structs (``publish`` of a message object, and the object built
for every delivery), not by the model. ``Publisher.publish(bytes)`` and ``raw=True`` subscriptions
skip both; these functions build and read the same CDR (XCDR1, what rmw_fastrtps sends) directly.

Layout: a 4-byte encapsulation header (``00 01 00 00`` = CDR little endian; ``00 00`` = big
endian), then the fields, each primitive aligned to its size (at most 8) relative to the end of
that header; strings and sequences are prefixed by a uint32 count (a string's counts its NUL); an
empty float64 sequence adds no alignment. Encoders write little endian with zeroed padding and
exactly the payload length (no trailing bytes). Decoders read either byte order; a buffer that
does not hold the type raises ``WireError``.

Shapes (the nodes' and the loader's): ``clock`` → ``(t_ns,)``; ``vector3_stamped`` → ``(t_ns, x,
y, z)``; ``twist_or_accel_stamped`` → ``(t_ns, linear x, y, z, angular x, y, z)``; ``imu`` →
``(t_ns, angular_velocity x, y, z)``; ``joint_state`` → ``(t_ns, names, position, velocity,
effort)``.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from functools import cache
from typing import Any

from gimbal_common.ros import topics

NS_PER_S = 1_000_000_000
_ENCAPSULATION_LE = b"\x00\x01\x00\x00"

Decoded = tuple[Any, ...]


class WireError(ValueError):
    """A buffer that is not a well-formed CDR message of the expected type."""


# ----------------------------------------------------------------------------------------- encode
@cache
def _header_bytes(frame: str) -> tuple[bytes, int]:
    """The frame_id part of a std_msgs/Header (uint32 length, chars, NUL) and the padding that
    aligns what follows to 8 (body offset 8 + len(part), as the stamp takes body bytes 0..7)."""
    data = frame.encode() + b"\x00"
    part = struct.pack("<I", len(data)) + data
    return part, -(8 + len(part)) % 8


def _stamp(t_ns: int) -> bytes:
    return struct.pack("<iI", t_ns // NS_PER_S, t_ns % NS_PER_S)


def _stamped(t_ns: int, frame: str, fmt: str, *values: float) -> bytes:
    """Header, padding to 8, then float64 ``values``: Vector3Stamped, TwistStamped, AccelStamped,
    Imu (every field after their Header is float64)."""
    part, pad = _header_bytes(frame)
    return b"".join(
        (_ENCAPSULATION_LE, _stamp(t_ns), part, bytes(pad), struct.pack(fmt, *map(float, values)))
    )


def clock(t_ns: int) -> bytes:
    """rosgraph_msgs/Clock."""
    return _ENCAPSULATION_LE + _stamp(t_ns)


def vector3_stamped(t_ns: int, frame: str, x: float, y: float, z: float) -> bytes:
    return _stamped(t_ns, frame, "<3d", x, y, z)


def base_twist(t_ns: int, omega: Sequence[float]) -> bytes:
    """geometry_msgs/TwistStamped: base angular rate (rad/s) in frame base; linear zero."""
    return _stamped(t_ns, topics.FRAME_BASE, "<6d", 0.0, 0.0, 0.0, *omega)


def base_accel(t_ns: int, omega_dot: Sequence[float], linear: Sequence[float]) -> bytes:
    """geometry_msgs/AccelStamped: linear (m/s²) then angular (rad/s²) acceleration, frame base."""
    return _stamped(t_ns, topics.FRAME_BASE, "<6d", *linear, *omega_dot)


def los_command(t_ns: int, elevation: float, azimuth: float) -> bytes:
    """A LOS rate (rad/s) or angle (rad) command: y elevation, z azimuth (frame gimbal_inner)."""
    return vector3_stamped(t_ns, topics.FRAME_INNER, 0.0, elevation, azimuth)


def los_rate(t_ns: int, omega_a: Sequence[float]) -> bytes:
    return vector3_stamped(t_ns, topics.FRAME_INNER, *omega_a)


def los_angle(t_ns: int, elevation: float, azimuth: float) -> bytes:
    return vector3_stamped(t_ns, topics.FRAME_INNER, 0.0, elevation, azimuth)


# Quaternion (x, y, z, w) at its message default, then orientation covariance[0] = -1 (REP-145).
_NO_ORIENTATION = (0.0, 0.0, 0.0, 1.0, -1.0) + (0.0,) * 8


def gyro(t_ns: int, rate_rde: Sequence[float], noise_density: float = 0.0) -> bytes:
    """sensor_msgs/Imu: measured inertial rates of the inner gimbal with their variance on the
    covariance diagonal; no orientation, no linear acceleration (covariance[0] = -1, REP-145)."""
    var = float(noise_density) ** 2
    cov = (var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, var)
    no_linear = (0.0, 0.0, 0.0, -1.0) + (0.0,) * 8
    return _stamped(t_ns, topics.FRAME_INNER, "<37d", *_NO_ORIENTATION, *rate_rde, *cov, *no_linear)


@cache
def _names_bytes(names: tuple[str, ...]) -> bytes:
    """An empty frame_id and the name sequence of a JointState: body bytes 8 onwards."""
    out = bytearray(struct.pack("<I", 1) + b"\x00")  # frame_id "" (length counts the NUL)
    out += bytes(-(8 + len(out)) % 4) + struct.pack("<I", len(names))
    for name in names:
        out += bytes(-(8 + len(out)) % 4)
        data = name.encode() + b"\x00"
        out += struct.pack("<I", len(data)) + data
    return bytes(out)


def _doubles(out: bytearray, values: Sequence[float]) -> None:
    out += bytes(-(len(out) - 4) % 4)
    out += struct.pack("<I", len(values))
    if values:
        out += bytes(-(len(out) - 4) % 8)
        out += struct.pack(f"<{len(values)}d", *map(float, values))


def joint_state(
    t_ns: int,
    names: Sequence[str],
    position: Sequence[float] = (),
    velocity: Sequence[float] = (),
    effort: Sequence[float] = (),
) -> bytes:
    """sensor_msgs/JointState with an empty frame_id."""
    out = bytearray(_ENCAPSULATION_LE + _stamp(t_ns) + _names_bytes(tuple(names)))
    for seq in (position, velocity, effort):
        _doubles(out, seq)
    return bytes(out)


def joint_states(
    t_ns: int, position: Sequence[float], velocity: Sequence[float], effort: Sequence[float]
) -> bytes:
    """The gimbal's joint angles (rad), relative rates (rad/s) and motor torques (N·m)."""
    return joint_state(t_ns, topics.JOINTS, position, velocity, effort)


def motor_voltage(t_ns: int, joints: Sequence[str], volts: Sequence[float]) -> bytes:
    """Armature voltage per joint in ``effort`` (V); ``joints`` are the axes this controller serves."""
    return joint_state(t_ns, joints, effort=volts)


def motor_current(t_ns: int, currents: Sequence[float]) -> bytes:
    """Armature current (A) per joint (azimuth, elevation) in ``effort``."""
    return joint_state(t_ns, topics.JOINTS, effort=currents)


def disturbance(t_ns: int, dynamic_az: float, dynamic_el: float, static_az: float, static_el: float) -> bytes:
    """Disturbance torques (N·m) per axis in ``effort``, named per DISTURBANCE_NAMES."""
    return joint_state(t_ns, topics.DISTURBANCE_NAMES, effort=(dynamic_az, dynamic_el, static_az, static_el))


# ----------------------------------------------------------------------------------------- decode
def _order(data: bytes, minimum: int) -> str:
    if len(data) < minimum or data[0] != 0 or data[1] > 1:
        raise WireError(
            f"not a CDR message of at least {minimum} bytes "
            f"(encapsulation {bytes(data[:4]).hex()}, {len(data)} bytes)"
        )
    return "<" if data[1] else ">"


@cache
def _fmt(order: str, code: str) -> struct.Struct:
    return struct.Struct(order + code)


def _at(pos: int, n: int) -> int:
    """Absolute ``pos`` aligned to ``n`` relative to the CDR body at offset 4."""
    return 4 + ((pos - 4 + n - 1) & ~(n - 1))


def _stamped_floats(data: bytes, n: int, skip: int = 0, total: int | None = None) -> Decoded:
    """(t_ns, the ``n`` float64 after a Header, its padding and ``skip`` float64) of a message
    whose fields after the Header are ``total`` float64 (default n): a shorter buffer is refused."""
    order = _order(data, 16)
    try:
        sec, nsec, length = _fmt(order, "iII").unpack_from(data, 4)
        start = _at(16 + length, 8)
        values = _fmt(order, f"{n}d").unpack_from(data, start + 8 * skip)
    except struct.error as exc:
        raise WireError(str(exc)) from None
    if len(data) < start + 8 * (total or n):
        raise WireError(f"{len(data)} bytes: too short for {total or n} float64 after the header")
    return (sec * NS_PER_S + nsec, *values)


def read_clock(data: bytes) -> Decoded:
    """rosgraph_msgs/Clock → (t_ns,)."""
    sec, nsec = _fmt(_order(data, 12), "iI").unpack_from(data, 4)
    return (sec * NS_PER_S + nsec,)


def read_vector3_stamped(data: bytes) -> Decoded:
    """geometry_msgs/Vector3Stamped → (t_ns, x, y, z)."""
    return _stamped_floats(data, 3)


def read_twist_or_accel_stamped(data: bytes) -> Decoded:
    """geometry_msgs/TwistStamped or AccelStamped → (t_ns, linear x y z, angular x y z)."""
    return _stamped_floats(data, 6)


def read_imu(data: bytes) -> Decoded:
    """sensor_msgs/Imu → (t_ns, angular_velocity x, y, z): after the quaternion (4 float64) and its
    3x3 covariance (9 float64)."""
    return _stamped_floats(data, 3, skip=13, total=37)


def read_joint_state(data: bytes) -> Decoded:
    """sensor_msgs/JointState → (t_ns, names, position, velocity, effort)."""
    order = _order(data, 16)
    u32 = _fmt(order, "I")
    try:
        sec, nsec, length = _fmt(order, "iII").unpack_from(data, 4)
        pos = _at(16 + length, 4)
        (count,) = u32.unpack_from(data, pos)
        pos += 4
        names = []
        for _ in range(count):
            pos = _at(pos, 4)
            (n,) = u32.unpack_from(data, pos)
            names.append(data[pos + 4 : pos + 3 + n].decode())  # n counts the NUL
            pos += 4 + n
        seqs = []
        for _ in range(3):
            pos = _at(pos, 4)
            (n,) = u32.unpack_from(data, pos)
            pos += 4
            if n:
                pos = _at(pos, 8)
                seqs.append(_fmt(order, f"{n}d").unpack_from(data, pos))
                pos += 8 * n
            else:
                seqs.append(())
    except (struct.error, UnicodeDecodeError) as exc:
        raise WireError(f"JointState: {exc}") from None
    if pos > len(data):
        raise WireError("JointState: sequences run past the end of the buffer")
    return (sec * NS_PER_S + nsec, names, *seqs)


READERS: dict[str, Callable[[bytes], Decoded]] = {
    "rosgraph_msgs/msg/Clock": read_clock,
    "geometry_msgs/msg/Vector3Stamped": read_vector3_stamped,
    "geometry_msgs/msg/TwistStamped": read_twist_or_accel_stamped,
    "geometry_msgs/msg/AccelStamped": read_twist_or_accel_stamped,
    "sensor_msgs/msg/Imu": read_imu,
    "sensor_msgs/msg/JointState": read_joint_state,
}
