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

Shapes (the nodes' and the loader's, described once in ``STAMPED``, ``JOINT_ARRAYS``, ``READERS``):
``clock`` → ``(t_ns,)``; ``vector3_stamped`` → ``(t_ns, x, y, z)``; ``twist_or_accel_stamped`` →
``(t_ns, linear x, y, z, angular x, y, z)``; ``imu`` → ``(t_ns, angular_velocity x, y, z)``;
``joint_state`` → ``(t_ns, names, position, velocity, effort)``. The recording's bulk layouts, the
run-data schema's slices and the loader's reading of generically decoded messages derive from it.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any

from gimbal_common.ros import topics
from gimbal_common.timebase import NS_PER_S

_ENCAPSULATION_LE = b"\x00\x01\x00\x00"
_STAMP = (struct.Struct(">iI").unpack_from, struct.Struct("<iI").unpack_from)  # by byte order
_CLOCK = struct.Struct("<4siI")

Decoded = tuple[Any, ...]


class WireError(ValueError):
    """A buffer that is not a well-formed CDR message of the expected type."""


# ------------------------------------------------------------------------------------------ shapes
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"  # a Time (sec, nanosec), no Header
JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"
JOINT_ARRAYS = ("position", "velocity", "effort")  # a JointState's float64 sequences, in CDR order


@dataclass(frozen=True)
class Stamped:
    """A stamped type whose every field after the Header is float64: each one's field path, in CDR
    order, and the ones its reader returns (a contiguous run of them: Imu's angular velocity)."""

    floats: tuple[str, ...]
    returned: tuple[str, ...] = ()  # () = all

    @property
    def first(self) -> int:
        """Index in ``floats`` of the first value the reader returns."""
        return self.floats.index(self.returned[0]) if self.returned else 0

    @property
    def read(self) -> tuple[str, ...]:
        """The field paths of the values the reader returns, in order."""
        return self.returned or self.floats


def _xyz(field: str, axes: str = "xyz") -> tuple[str, ...]:
    return tuple(f"{field}.{a}" for a in axes)


def _covariance(field: str) -> tuple[str, ...]:
    return tuple(f"{field}[{i}]" for i in range(9))


STAMPED: dict[str, Stamped] = {
    "geometry_msgs/msg/Vector3Stamped": Stamped(_xyz("vector")),
    "geometry_msgs/msg/TwistStamped": Stamped(_xyz("twist.linear") + _xyz("twist.angular")),
    "geometry_msgs/msg/AccelStamped": Stamped(_xyz("accel.linear") + _xyz("accel.angular")),
    "sensor_msgs/msg/Imu": Stamped(
        _xyz("orientation", "xyzw") + _covariance("orientation_covariance")
        + _xyz("angular_velocity") + _covariance("angular_velocity_covariance")
        + _xyz("linear_acceleration") + _covariance("linear_acceleration_covariance"),
        returned=_xyz("angular_velocity"),
    ),
}  # fmt: skip


# ----------------------------------------------------------------------------------------- encode
# Each message shape (a stamped type's frame and float64 count; a JointState's names and sequence
# lengths) is compiled once into one ``struct.Struct`` whose ``s`` fields hold the bytes that every
# message of that shape shares (frame_id, names, counts, zeroed padding): a message is then one
# ``pack`` call of its stamp and values (field-by-field encoders cost a composed graph much of
# its CPU: bench/README.md, a composed step).
_U32 = struct.Struct("<I").pack


def _string(text: str) -> bytes:
    """A CDR string: uint32 count (its NUL included), the UTF-8 chars, NUL (aligned by the caller)."""
    data = text.encode()
    return _U32(len(data) + 1) + data + b"\x00"


@cache
def _header_bytes(frame: str) -> tuple[bytes, int]:
    """The frame_id part of a std_msgs/Header and the padding that aligns what follows to 8 (body
    offset 8 + len(part), as the stamp takes body bytes 0..7)."""
    part = _string(frame)
    return part, -(8 + len(part)) % 8


@cache
def _stamped_layout(frame: str, n: int) -> tuple[struct.Struct, bytes]:
    """Header (encapsulation, stamp, ``frame``), padding to 8, then ``n`` float64: the Struct and
    its constant part (frame_id and padding)."""
    part, pad = _header_bytes(frame)
    constant = part + bytes(pad)
    return struct.Struct(f"<4siI{len(constant)}s{n}d"), constant


def _stamped(t_ns: int, frame: str, n: int, values: Sequence[float]) -> bytes:
    """Header, padding to 8, then the ``n`` float64 ``values``: Vector3Stamped, TwistStamped,
    AccelStamped, Imu (every field after their Header is float64)."""
    layout, constant = _stamped_layout(frame, n)
    sec, nsec = divmod(t_ns, NS_PER_S)
    return layout.pack(_ENCAPSULATION_LE, sec, nsec, constant, *values)


def _stamped_encoder(
    frame: str, n: int, head: Sequence[float] = (), tail: Sequence[float] = ()
) -> Callable[..., bytes]:
    """``_stamped`` of one frame and ``n`` float64 of which the first are always ``head`` and the
    last always ``tail``: ``encode(t_ns, *the others)``."""
    constant = _stamped_layout(frame, n)[1] + struct.pack(f"<{len(head)}d", *head)
    tail_bytes = struct.pack(f"<{len(tail)}d", *tail)
    pack = struct.Struct(f"<4siI{len(constant)}s{n - len(head) - len(tail)}d{len(tail_bytes)}s").pack

    def encode(t_ns: int, *values: float) -> bytes:
        sec, nsec = divmod(t_ns, NS_PER_S)
        return pack(_ENCAPSULATION_LE, sec, nsec, constant, *values, tail_bytes)

    return encode


def clock(t_ns: int) -> bytes:
    """rosgraph_msgs/Clock."""
    return _CLOCK.pack(_ENCAPSULATION_LE, *divmod(t_ns, NS_PER_S))


def vector3_stamped(t_ns: int, frame: str, x: float, y: float, z: float) -> bytes:
    return _stamped(t_ns, frame, 3, (x, y, z))


_base6 = _stamped_encoder(topics.FRAME_BASE, len(STAMPED["geometry_msgs/msg/TwistStamped"].floats))
_inner3 = _stamped_encoder(topics.FRAME_INNER, len(STAMPED["geometry_msgs/msg/Vector3Stamped"].floats))


def base_twist(t_ns: int, omega: Sequence[float]) -> bytes:
    """geometry_msgs/TwistStamped: base angular rate (rad/s) in frame base; linear zero."""
    return _base6(t_ns, 0.0, 0.0, 0.0, *omega)


def base_accel(t_ns: int, omega_dot: Sequence[float], linear: Sequence[float]) -> bytes:
    """geometry_msgs/AccelStamped: linear (m/s²) then angular (rad/s²) acceleration, frame base."""
    return _base6(t_ns, *linear, *omega_dot)


def los_command(t_ns: int, elevation: float, azimuth: float) -> bytes:
    """A LOS rate (rad/s) or angle (rad) command: y elevation, z azimuth (frame gimbal_inner)."""
    return _inner3(t_ns, 0.0, elevation, azimuth)


def los_rate(t_ns: int, omega_a: Sequence[float]) -> bytes:
    return _inner3(t_ns, *omega_a)


def los_angle(t_ns: int, elevation: float, azimuth: float) -> bytes:
    return _inner3(t_ns, 0.0, elevation, azimuth)


# Quaternion (x, y, z, w) at its message default, then orientation covariance[0] = -1 (REP-145).
_NO_ORIENTATION = (0.0, 0.0, 0.0, 1.0, -1.0) + (0.0,) * 8


def gyro(t_ns: int, rate_rde: Sequence[float], noise_density: float = 0.0) -> bytes:
    """sensor_msgs/Imu: measured inertial rates of the inner gimbal with their variance on the
    covariance diagonal; no orientation, no linear acceleration (covariance[0] = -1, REP-145)."""
    var = float(noise_density) ** 2
    return _imu(t_ns, *rate_rde, var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, var)


_NO_LINEAR = (0.0, 0.0, 0.0, -1.0) + (0.0,) * 8  # linear acceleration and its covariance (REP-145)
_IMU = STAMPED["sensor_msgs/msg/Imu"]
_IMU_LINEAR = sum(path.startswith("linear_acceleration") for path in _IMU.floats)
if len(_NO_ORIENTATION) != _IMU.first or len(_NO_LINEAR) != _IMU_LINEAR:
    raise ImportError("gimbal_common.ros.wire: the Imu encoder's constant parts do not follow STAMPED")
_imu = _stamped_encoder(topics.FRAME_INNER, len(_IMU.floats), head=_NO_ORIENTATION, tail=_NO_LINEAR)


@cache
def _joint_state_layout(
    names: tuple[str, ...], lengths: tuple[int, int, int]
) -> tuple[struct.Struct, bytes, bytes, bytes]:
    """A JointState with an empty frame_id, ``names`` and position, velocity, effort of ``lengths``:
    the Struct (encapsulation, stamp, then per sequence the constant bytes before its float64) and
    those three constant parts (frame_id, names, counts, padding)."""
    constant = bytearray()
    body = 8  # offset in the body (after the encapsulation header): the stamp took bytes 0..7

    def put(data: bytes) -> None:
        nonlocal body
        constant.extend(data)
        body += len(data)

    def align(n: int) -> None:
        put(bytes(-body % n))

    put(_string(""))  # frame_id
    align(4)
    put(_U32(len(names)))
    for name in names:
        align(4)
        put(_string(name))
    fmt, constants = "<4siI", []
    for n in lengths:
        align(4)
        put(_U32(n))
        if n:  # an empty float64 sequence adds no alignment
            align(8)
        fmt += f"{len(constant)}s{n}d"
        constants.append(bytes(constant))
        constant.clear()
        body += 8 * n
    return struct.Struct(fmt), *constants


def joint_state(
    t_ns: int,
    names: Sequence[str],
    position: Sequence[float] = (),
    velocity: Sequence[float] = (),
    effort: Sequence[float] = (),
) -> bytes:
    """sensor_msgs/JointState with an empty frame_id."""
    lengths = (len(position), len(velocity), len(effort))
    layout, c_pos, c_vel, c_eff = _joint_state_layout(tuple(names), lengths)
    sec, nsec = divmod(t_ns, NS_PER_S)
    return layout.pack(_ENCAPSULATION_LE, sec, nsec, c_pos, *position, c_vel, *velocity, c_eff, *effort)


def _joint_state_encoder(names: tuple[str, ...], lengths: tuple[int, int, int]) -> Callable[..., bytes]:
    """``joint_state`` of these ``names`` and sequence ``lengths``: ``encode(t_ns, *position,
    *velocity, *effort)`` (the loop's fixed shapes: no layout lookup per message)."""
    layout, c_pos, c_vel, c_eff = _joint_state_layout(names, lengths)
    pack, n_pos, n_vel = layout.pack, lengths[0], lengths[0] + lengths[1]

    def encode(t_ns: int, *values: float) -> bytes:
        sec, nsec = divmod(t_ns, NS_PER_S)
        return pack(
            _ENCAPSULATION_LE, sec, nsec, c_pos, *values[:n_pos], c_vel, *values[n_pos:n_vel], c_eff,
            *values[n_vel:],
        )  # fmt: skip

    return encode


_JOINTS = topics.JOINTS, topics.JOINTS + topics.MOTOR_JOINTS  # joint_states without, with the motor side
_joint_states = {len(n): _joint_state_encoder(n, (len(n),) * 3) for n in _JOINTS}
_motor_current = _joint_state_encoder(topics.JOINTS, (0, 0, len(topics.JOINTS)))
_disturbance = _joint_state_encoder(topics.DISTURBANCE_NAMES, (0, 0, len(topics.DISTURBANCE_NAMES)))


def joint_states(
    t_ns: int, position: Sequence[float], velocity: Sequence[float], effort: Sequence[float]
) -> bytes:
    """The gimbal's joint angles (rad), relative rates (rad/s) and motor torques (N·m); with four
    values each, then the motor side (topics.MOTOR_JOINTS: rotor angles, rates, shaft torques)."""
    encode = _joint_states.get(len(position))
    if encode is not None and len(velocity) == len(effort) == len(position):
        return encode(t_ns, *position, *velocity, *effort)
    names = topics.JOINTS if len(position) == len(topics.JOINTS) else topics.JOINTS + topics.MOTOR_JOINTS
    return joint_state(t_ns, names, position, velocity, effort)


def motor_voltage(t_ns: int, joints: Sequence[str], volts: Sequence[float]) -> bytes:
    """Armature voltage per joint in ``effort`` (V); ``joints`` are the axes this controller serves."""
    return joint_state(t_ns, joints, effort=volts)


def motor_current(t_ns: int, currents: Sequence[float]) -> bytes:
    """Armature current (A) per joint (azimuth, elevation) in ``effort``."""
    if len(currents) == len(topics.JOINTS):
        return _motor_current(t_ns, *currents)
    return joint_state(t_ns, topics.JOINTS, effort=currents)


def disturbance(t_ns: int, dynamic_az: float, dynamic_el: float, static_az: float, static_el: float) -> bytes:
    """Disturbance torques (N·m) per axis in ``effort``, named per DISTURBANCE_NAMES."""
    return _disturbance(t_ns, dynamic_az, dynamic_el, static_az, static_el)


# A DiagnosticArray of one DiagnosticStatus: encapsulation, stamp, frame_id "" (uint32 1, NUL),
# padding to 4, the status sequence's count (1), the status's level (one octet), then its strings.
_DIAGNOSTICS_HEAD = struct.Struct("<4siII4xIc")


def diagnostic_array(
    t_ns: int, level: bytes, name: str, message: str, hardware_id: str, values: dict[str, object]
) -> bytes:
    """A diagnostic_msgs/DiagnosticArray of one DiagnosticStatus (``level`` its octet; ``values``
    as KeyValue strings), stamped ``t_ns``, with zeroed padding."""
    sec, nsec = divmod(t_ns, NS_PER_S)
    parts = [_DIAGNOSTICS_HEAD.pack(_ENCAPSULATION_LE, sec, nsec, 1, 1, level)]
    pos = _DIAGNOSTICS_HEAD.size  # from the buffer's start: the same alignment modulo 4 as the body's

    def put(data: bytes) -> None:
        nonlocal pos
        pad = bytes(-pos % 4)
        parts.append(pad + data)
        pos += len(pad) + len(data)

    for text in (name, message, hardware_id):
        put(_string(text))
    put(_U32(len(values)))
    for key, value in values.items():
        put(_string(str(key)))
        put(_string(str(value)))
    return b"".join(parts)


# ------------------------------------------------------------------------- encode, with its reading
# In one process (``gimbal_common.ros.inprocess``) a reader is handed what its reader of ``READERS``
# would decode from a message's bytes, without decoding them: each ``*_wired`` gives (the bytes,
# that tuple), both made from the same values, taken as Python floats (what ``struct`` gives back:
# a numpy float64 or an int would reach the reader as another type than the bytes give it).
# tests/test_ros_wire.py reads every one's bytes back against its tuple, type for type.
Wired = tuple[bytes, Decoded]


def clock_wired(t_ns: int) -> Wired:
    return clock(t_ns), (t_ns,)


def base_twist_wired(t_ns: int, omega: Sequence[float]) -> Wired:
    """``base_twist`` and its ``read_twist_or_accel_stamped``."""
    x, y, z = omega
    decoded = (t_ns, 0.0, 0.0, 0.0, float(x), float(y), float(z))
    return _base6(*decoded), decoded


def base_accel_wired(t_ns: int, omega_dot: Sequence[float], linear: Sequence[float]) -> Wired:
    """``base_accel`` and its ``read_twist_or_accel_stamped``."""
    (a, b, c), (x, y, z) = linear, omega_dot
    decoded = (t_ns, float(a), float(b), float(c), float(x), float(y), float(z))
    return _base6(*decoded), decoded


def los_command_wired(t_ns: int, elevation: float, azimuth: float) -> Wired:
    """``los_command`` (and ``los_angle``: the same message) and its ``read_vector3_stamped``."""
    decoded = (t_ns, 0.0, float(elevation), float(azimuth))
    return _inner3(*decoded), decoded


def los_rate_wired(t_ns: int, omega_a: Sequence[float]) -> Wired:
    """``los_rate`` and its ``read_vector3_stamped``."""
    x, y, z = omega_a
    decoded = (t_ns, float(x), float(y), float(z))
    return _inner3(*decoded), decoded


def gyro_wired(t_ns: int, rate_rde: Sequence[float], noise_density: float = 0.0) -> Wired:
    """``gyro`` and its ``read_imu`` (the angular velocity only)."""
    x, y, z = rate_rde
    decoded = (t_ns, float(x), float(y), float(z))
    var = float(noise_density) ** 2
    return _imu(*decoded, var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, var), decoded


def joint_states_wired(
    t_ns: int, position: Sequence[float], velocity: Sequence[float], effort: Sequence[float]
) -> Wired:
    """``joint_states`` and its ``read_joint_state``."""
    p, v, e = tuple(map(float, position)), tuple(map(float, velocity)), tuple(map(float, effort))
    names = topics.JOINTS if len(p) == len(topics.JOINTS) else topics.JOINTS + topics.MOTOR_JOINTS
    return joint_states(t_ns, p, v, e), (t_ns, list(names), p, v, e)


def motor_voltage_wired(t_ns: int, joints: Sequence[str], volts: Sequence[float]) -> Wired:
    """``motor_voltage`` and its ``read_joint_state``."""
    e = tuple(map(float, volts))
    return joint_state(t_ns, joints, effort=e), (t_ns, list(joints), (), (), e)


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


def _stamped_floats_any(data: bytes, n: int, skip: int, total: int) -> Decoded:
    order = _order(data, 16)
    try:
        sec, nsec, length = _fmt(order, "iII").unpack_from(data, 4)
        start = _at(16 + length, 8)
        values = _fmt(order, f"{n}d").unpack_from(data, start + 8 * skip)
    except struct.error as exc:
        raise WireError(str(exc)) from None
    if len(data) < start + 8 * total:
        raise WireError(f"{len(data)} bytes: too short for {total} float64 after the header")
    return (sec * NS_PER_S + nsec, *values)


class _Shapes(dict):
    """Buffer length -> the reader of the message shape of that length this process met first (a
    compiled ``struct``): a buffer of that shape is read by one ``unpack`` and a compare of its
    constant bytes (the reader returns None for any other: then the field-by-field reader reads
    it). A shape is learnt from a buffer that this module's encoder of the same values gives back
    byte for byte (little endian, zeroed padding: what every node here sends), so a known shape
    reads exactly what the field-by-field reader reads. At most ``LIMIT`` shapes are kept."""

    LIMIT = 32

    def learn(self, length: int, read: Callable[[bytes], Decoded | None]) -> None:
        if len(self) < self.LIMIT:
            self.setdefault(length, read)


def _stamped_shape_reader(
    constant: bytes, total: int, n: int, skip: int
) -> tuple[int, Callable[[bytes], Decoded | None]]:
    """(buffer length, reader) of a stamped message whose Header's frame part is ``constant``."""
    unpack = struct.Struct(f"<4siI{len(constant)}s{8 * skip}x{n}d").unpack_from

    def read(data: bytes) -> Decoded | None:
        enc, sec, nsec, frame, *values = unpack(data)
        if enc != _ENCAPSULATION_LE or frame != constant:
            return None
        return (sec * NS_PER_S + nsec, *values)

    return struct.calcsize(f"<4siI{len(constant)}s{total}d"), read


def _stamped_reader(shape: Stamped) -> Callable[[bytes], Decoded]:
    """A reader of (t_ns, the float64 ``shape`` returns) of a message of that shape: the values
    after the Header, its padding and the floats before them; a shorter buffer is refused."""
    n, skip, total = len(shape.read), shape.first, len(shape.floats)
    shapes = _Shapes()
    known_shape = shapes.get

    def read_stamped(data: bytes) -> Decoded:
        known = known_shape(len(data))  # its length's known shape, if any
        if known is not None and (got := known(data)) is not None:
            return got
        decoded = _stamped_floats_any(data, n, skip, total)
        if data[:4] == _ENCAPSULATION_LE:
            (length,) = struct.unpack_from("<I", data, 12)
            try:
                frame = bytes(data[16 : 15 + length]).decode()
            except UnicodeDecodeError:
                return decoded
            size, read = _stamped_shape_reader(_stamped_layout(frame, total)[1], total, n, skip)
            if size == len(data) and read(data) == decoded:
                shapes.learn(size, read)
        return decoded

    return read_stamped


def stamp_ns(cdr: bytes) -> int:
    """The stamp (ns) of a CDR message whose first field is a Header or a Time (sec, nanosec), in
    the byte order its encapsulation names (an odd kind: little endian). struct.error if shorter."""
    sec, nanosec = _STAMP[cdr[1] & 1](cdr, 4)
    return sec * NS_PER_S + nanosec


def read_clock(data: bytes) -> Decoded:
    """rosgraph_msgs/Clock → (t_ns,)."""
    sec, nsec = _fmt(_order(data, 12), "iI").unpack_from(data, 4)
    return (sec * NS_PER_S + nsec,)


_STAMPED_READERS = {name: _stamped_reader(shape) for name, shape in STAMPED.items()}

read_vector3_stamped = _STAMPED_READERS["geometry_msgs/msg/Vector3Stamped"]
"""geometry_msgs/Vector3Stamped → (t_ns, x, y, z)."""

read_twist_or_accel_stamped = _STAMPED_READERS["geometry_msgs/msg/TwistStamped"]
"""geometry_msgs/TwistStamped or AccelStamped → (t_ns, linear x y z, angular x y z)."""

read_imu = _STAMPED_READERS["sensor_msgs/msg/Imu"]
"""sensor_msgs/Imu → (t_ns, angular_velocity x, y, z): after the quaternion (4 float64) and its
3x3 covariance (9 float64)."""


def read_joint_state(data: bytes) -> Decoded:
    """sensor_msgs/JointState → (t_ns, names, position, velocity, effort)."""
    known = _JOINT_STATE_SHAPES.get(len(data))  # its length's known shape, if any
    if known is not None and (got := known(data)) is not None:
        return got
    decoded = _read_joint_state_any(data)
    t_ns, names, *arrays = decoded
    if joint_state(t_ns, names, *arrays) == data:
        size, read = _joint_state_shape_reader(tuple(names), tuple(len(a) for a in arrays))
        _JOINT_STATE_SHAPES.learn(size, read)
    return decoded


def _joint_state_shape_reader(
    names: tuple[str, ...], lengths: tuple[int, int, int]
) -> tuple[int, Callable[[bytes], Decoded | None]]:
    """(buffer length, reader) of the JointStates ``joint_state`` writes for ``names`` and sequences
    of ``lengths``."""
    layout, c_pos, c_vel, c_eff = _joint_state_layout(names, lengths)
    unpack, as_list = layout.unpack, list
    i_vel = 4 + lengths[0]  # the index of each constant part in what ``unpack`` gives
    i_eff = i_vel + 1 + lengths[1]

    def read(data: bytes) -> Decoded | None:
        v = unpack(data)
        if v[0] != _ENCAPSULATION_LE or v[3] != c_pos or v[i_vel] != c_vel or v[i_eff] != c_eff:
            return None
        return (v[1] * NS_PER_S + v[2], as_list(names), v[4:i_vel], v[i_vel + 1 : i_eff], v[i_eff + 1 :])

    return layout.size, read


_JOINT_STATE_SHAPES = _Shapes()


def _read_joint_state_any(data: bytes) -> Decoded:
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
        for _ in JOINT_ARRAYS:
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
    CLOCK_TYPE: read_clock,
    **_STAMPED_READERS,
    JOINT_STATE_TYPE: read_joint_state,
}
