"""gimbal_common.ros.wire against two independent CDR implementations: rclpy's typesupport (what
rmw_fastrtps sends and receives) and rosbags' serializer (little and big endian)."""

from __future__ import annotations

import random

import pytest
from geometry_msgs.msg import AccelStamped, TwistStamped, Vector3Stamped
from gimbal_common.ros import topics, wire
from gimbal_common.ros.messages import stamp
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from gimbal_ws.recording import cdr

RNG = random.Random(7)
T_NS = 1_234_567_891_011


def _f() -> float:
    return RNG.uniform(-1e3, 1e3)


def _vector3(frame: str, x: float, y: float, z: float) -> Vector3Stamped:
    msg = Vector3Stamped()
    msg.header.stamp, msg.header.frame_id = stamp(T_NS), frame
    msg.vector.x, msg.vector.y, msg.vector.z = x, y, z
    return msg


def _joint_state(names, position=(), velocity=(), effort=()) -> JointState:
    msg = JointState(name=list(names), position=list(position), velocity=list(velocity))
    msg.effort = list(effort)
    msg.header.stamp = stamp(T_NS)
    return msg


def _cases():
    """(encoded bytes, the reference rclpy message built field by field, its type)."""
    w, wd, lin = (_f(), _f(), _f()), (_f(), _f(), _f()), (_f(), _f(), _f())
    twist = TwistStamped()
    twist.header.stamp, twist.header.frame_id = stamp(T_NS), topics.FRAME_BASE
    twist.twist.angular.x, twist.twist.angular.y, twist.twist.angular.z = w
    accel = AccelStamped()
    accel.header.stamp, accel.header.frame_id = stamp(T_NS), topics.FRAME_BASE
    accel.accel.angular.x, accel.accel.angular.y, accel.accel.angular.z = wd
    accel.accel.linear.x, accel.accel.linear.y, accel.accel.linear.z = lin
    imu = Imu()
    imu.header.stamp, imu.header.frame_id = stamp(T_NS), topics.FRAME_INNER
    imu.orientation_covariance[0] = imu.linear_acceleration_covariance[0] = -1.0
    imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z = w
    for i in (0, 4, 8):
        imu.angular_velocity_covariance[i] = 0.02**2
    pos, vel, eff = (_f(), _f()), (_f(), _f()), (_f(), _f())
    dist = (_f(), _f(), _f(), _f())
    return [
        (wire.clock(T_NS), Clock(clock=stamp(T_NS)), Clock),
        (wire.base_twist(T_NS, w), twist, TwistStamped),
        (wire.base_accel(T_NS, wd, lin), accel, AccelStamped),
        (wire.los_rate(T_NS, w), _vector3(topics.FRAME_INNER, *w), Vector3Stamped),
        (wire.los_command(T_NS, w[0], w[1]), _vector3(topics.FRAME_INNER, 0.0, w[0], w[1]), Vector3Stamped),
        (wire.los_angle(T_NS, w[1], w[2]), _vector3(topics.FRAME_INNER, 0.0, w[1], w[2]), Vector3Stamped),
        (wire.gyro(T_NS, w, 0.02), imu, Imu),
        (wire.joint_states(T_NS, pos, vel, eff), _joint_state(topics.JOINTS, pos, vel, eff), JointState),
        (
            wire.motor_voltage(T_NS, ["elevation"], [3.5]),
            _joint_state(["elevation"], effort=[3.5]),
            JointState,
        ),
        (
            wire.motor_voltage(T_NS, list(topics.JOINTS), eff),
            _joint_state(topics.JOINTS, effort=eff),
            JointState,
        ),
        (wire.disturbance(T_NS, *dist), _joint_state(topics.DISTURBANCE_NAMES, effort=dist), JointState),
    ]


def _type_name(msg_type) -> str:
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def _expected(msg) -> tuple:
    """The tuple a reader must return for ``msg``."""
    if isinstance(msg, Clock):
        return (T_NS,)
    if isinstance(msg, Vector3Stamped):
        return (T_NS, msg.vector.x, msg.vector.y, msg.vector.z)
    if isinstance(msg, (TwistStamped, AccelStamped)):
        body = msg.twist if isinstance(msg, TwistStamped) else msg.accel
        return (T_NS, *(getattr(getattr(body, p), a) for p in ("linear", "angular") for a in "xyz"))
    if isinstance(msg, Imu):
        return (T_NS, msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z)
    return (T_NS, list(msg.name), tuple(msg.position), tuple(msg.velocity), tuple(msg.effort))


@pytest.mark.parametrize("index", range(11))
def test_encoders_give_what_rclpy_reads_and_the_exact_wire_size(index):
    data, reference, msg_type = _cases()[index]
    assert deserialize_message(data, msg_type) == reference
    # Exactly the payload rmw sends (serialize_message pads its buffer; cdr.serialize computes the size).
    assert len(data) == len(cdr.serialize(reference, _type_name(msg_type)))
    assert data[:4] == b"\x00\x01\x00\x00"


@pytest.mark.parametrize("index", range(11))
@pytest.mark.parametrize("little_endian", [True, False])
def test_readers_read_rclpy_and_rosbags_bytes_in_either_byte_order(index, little_endian):
    data, reference, msg_type = _cases()[index]
    read = wire.READERS[_type_name(msg_type)]
    assert read(data) == _expected(reference)
    assert read(serialize_message(reference)) == _expected(reference)
    store = get_typestore(Stores.ROS2_JAZZY)
    name = _type_name(msg_type)
    theirs = store.deserialize_cdr(data, name)
    other = bytes(store.serialize_cdr(theirs, name, little_endian=little_endian))
    assert other[1] == (1 if little_endian else 0)
    assert read(other) == _expected(reference)


@pytest.mark.parametrize("index", range(11))
def test_readers_refuse_truncated_and_foreign_buffers(index):
    data, _reference, msg_type = _cases()[index]
    read = wire.READERS[_type_name(msg_type)]
    cut = 8 if msg_type is Clock else len(data) - 8
    with pytest.raises(wire.WireError):
        read(data[:cut])
    with pytest.raises(wire.WireError):
        read(b"\x00\x03\x00\x00" + data[4:])  # an XCDR2 / parameter-list encapsulation


@pytest.mark.parametrize("index", range(11))
def test_encoders_give_rclpy_serialize_message_bytes_but_its_uninitialized_padding(index):
    """Byte for byte what rclpy's C serializer writes for the same message, except where it leaves
    alignment padding as it found it (ours is zeroed): any other difference (a value, a count, a
    string) would also fail ``deserialize_message(data) == reference`` above."""
    data, reference, _msg_type = _cases()[index]
    theirs = serialize_message(reference)
    assert len(theirs) >= len(data)
    differ = [i for i in range(len(data)) if data[i] != theirs[i]]
    assert all(data[i] == 0 for i in differ)
    assert all(i >= 4 and (i - 4) % 8 for i in differ)  # never the first byte of an aligned double


@pytest.mark.parametrize("index", range(11))
def test_readers_of_a_learnt_shape_read_what_the_field_by_field_reader_reads(index):
    """A shape is learnt from the first buffer; the next of that shape goes through its compiled
    reader; one with a padding byte set (rclpy may send that) still reads, field by field."""
    data, reference, msg_type = _cases()[index]
    read = wire.READERS[_type_name(msg_type)]
    assert read(data) == read(data) == read(bytes(data)) == _expected(reference)
    theirs = serialize_message(reference)[: len(data)]
    padded = bytes(b if b == d else 0xA5 for b, d in zip(theirs, data, strict=True))
    assert read(padded) == _expected(reference)


def test_a_joint_state_of_another_shape_with_the_same_length_reads_its_own_names():
    pos, vel, eff = (0.5, -0.25), (1.5, 2.5), (-3.0, 4.0)
    mine = wire.joint_states(T_NS, pos, vel, eff)
    assert wire.read_joint_state(mine) == (T_NS, list(topics.JOINTS), pos, vel, eff)  # learnt
    other = wire.joint_state(T_NS, ["a" * len(n) for n in topics.JOINTS], pos, vel, eff)
    assert len(other) == len(mine)
    assert wire.read_joint_state(other)[1] == ["a" * len(n) for n in topics.JOINTS]
    assert wire.read_joint_state(mine)[1] == list(topics.JOINTS)


def _float_paths(cls: type, prefix: str = "") -> list[str]:
    """Every float64 of a message class after its Header, by field path, in definition order
    (the order of the CDR), from the class's own field table (rosidl)."""
    import importlib

    out = []
    for name, kind in cls.get_fields_and_field_types().items():
        path = f"{prefix}{name}"
        if kind == "std_msgs/Header":
            continue
        if kind == "double":
            out.append(path)
        elif kind.startswith("double["):
            out += [f"{path}[{i}]" for i in range(int(kind[7:-1]))]
        else:
            package, _, type_name = kind.partition("/")
            nested = getattr(importlib.import_module(f"{package}.msg"), type_name)
            out += _float_paths(nested, f"{path}.")
    return out


@pytest.mark.parametrize("type_name", sorted(wire.STAMPED))
def test_the_stamped_shapes_are_the_message_definitions(type_name) -> None:
    """wire.STAMPED (which the recording's bulk layouts, the run-data slices and the loader derive
    from) names every float64 after the Header of each type, in the message's order."""
    cls = {c.__name__: c for c in (Vector3Stamped, TwistStamped, AccelStamped, Imu)}[type_name.split("/")[-1]]
    shape = wire.STAMPED[type_name]
    assert shape.floats == tuple(_float_paths(cls))
    assert shape.read == shape.floats[shape.first : shape.first + len(shape.read)]


@pytest.mark.parametrize(
    ("cls", "data"),
    [
        (Imu, wire.gyro(T_NS, (_f(), _f(), _f()), 0.5)),
        (TwistStamped, wire.base_twist(T_NS, (_f(), _f(), _f()))),
        (AccelStamped, wire.base_accel(T_NS, (_f(), _f(), _f()), (_f(), _f(), _f()))),
        (Vector3Stamped, wire.los_rate(T_NS, (_f(), _f(), _f()))),
        (JointState, wire.joint_states(T_NS, (_f(), _f()), (_f(), _f()), (_f(), _f()))),
        (Clock, wire.clock(T_NS)),
    ],
)
def test_a_generically_decoded_message_reads_as_wire_reads_it(cls, data) -> None:
    """The loader's fallback (a message the wire readers refuse, decoded by a generic decoder) gives
    the tuple of the wire reader: both from the one shape description."""
    from gimbal_ws.rundata.load import _normalize

    type_name = next(name for name in wire.READERS if name.endswith(f"/{cls.__name__}"))
    assert _normalize(type_name, deserialize_message(data, cls)) == wire.READERS[type_name](data)


@pytest.mark.parametrize("n", [2, 4])
def test_the_loop_shapes_encode_as_joint_state_does(n):
    """joint_states (with and without the motor side), motor_current and disturbance, each packed
    by a layout made once: the bytes ``joint_state`` writes field by field, for the same names."""
    rng = random.Random(n)
    names = (topics.JOINTS + topics.MOTOR_JOINTS)[:n]
    pos, vel, eff = ([rng.uniform(-5, 5) for _ in range(n)] for _ in range(3))
    t_ns = rng.randrange(0, 10**12)
    assert wire.joint_states(t_ns, pos, vel, eff) == wire.joint_state(t_ns, names, pos, vel, eff)
    cur = eff[:2]
    assert wire.motor_current(t_ns, cur) == wire.joint_state(t_ns, topics.JOINTS, effort=cur)
    dist = [rng.uniform(-1, 1) for _ in range(4)]
    assert wire.disturbance(t_ns, *dist) == wire.joint_state(t_ns, topics.DISTURBANCE_NAMES, effort=dist)


def _wired_cases():
    """(name, (bytes, decoded), the reader and the plain encoder's bytes) of every wire.*_wired,
    with numpy float64 and int values among the floats (what a node may hand them)."""
    import numpy as np

    f, n = np.float64(-0.0), np.float64(2.5e-7)
    three, four = (np.float64(_f()), 0, _f()), (_f(), n, _f(), f)
    eight = tuple(np.float64(_f()) for _ in range(8))
    nan = float("nan")
    return [
        ("clock", wire.clock_wired(T_NS), wire.read_clock, wire.clock(T_NS)),
        ("twist", wire.base_twist_wired(T_NS, three), wire.read_twist_or_accel_stamped,
         wire.base_twist(T_NS, three)),
        ("accel", wire.base_accel_wired(T_NS, three, (n, 1, f)), wire.read_twist_or_accel_stamped,
         wire.base_accel(T_NS, three, (n, 1, f))),
        ("command", wire.los_command_wired(T_NS, n, 0), wire.read_vector3_stamped,
         wire.los_command(T_NS, n, 0)),
        ("angle", wire.los_command_wired(T_NS, nan, f), wire.read_vector3_stamped,
         wire.los_angle(T_NS, nan, f)),
        ("rate", wire.los_rate_wired(T_NS, three), wire.read_vector3_stamped, wire.los_rate(T_NS, three)),
        ("gyro", wire.gyro_wired(T_NS, three, n), wire.read_imu, wire.gyro(T_NS, three, n)),
        ("joints", wire.joint_states_wired(T_NS, four[:2], three[:2], (f, 1)), wire.read_joint_state,
         wire.joint_states(T_NS, four[:2], three[:2], (f, 1))),
        ("joints, motor side", wire.joint_states_wired(T_NS, four, eight[:4], eight[4:]),
         wire.read_joint_state, wire.joint_states(T_NS, four, eight[:4], eight[4:])),
        ("voltage", wire.motor_voltage_wired(T_NS, ["elevation"], [n]), wire.read_joint_state,
         wire.motor_voltage(T_NS, ["elevation"], [n])),
        ("no voltage", wire.motor_voltage_wired(T_NS, [], []), wire.read_joint_state,
         wire.motor_voltage(T_NS, [], [])),
    ]  # fmt: skip


def _types(value) -> object:
    if isinstance(value, (tuple, list)):
        return type(value), [_types(v) for v in value]
    return type(value)


@pytest.mark.parametrize("case", _wired_cases(), ids=lambda c: c[0])
def test_a_wired_message_is_the_encoders_bytes_and_what_its_reader_reads_of_them(case) -> None:
    """In-process readers take the tuple instead of decoding the bytes (inprocess): the tuple must
    be what decoding gives, value for value (bit for bit: -0.0, NaN) and type for type, also when
    the node handed numpy floats or ints; the bytes are the plain encoder's."""
    _name, (data, decoded), read, plain = case
    assert data == plain
    got = read(data)
    assert _types(decoded) == _types(got)
    assert repr(decoded) == repr(got)  # NaN and -0.0 compare as themselves in their repr
    assert wire.struct.pack(f"<{len(_flat(decoded))}d", *_flat(decoded)) == wire.struct.pack(
        f"<{len(_flat(got))}d", *_flat(got)
    )


def _flat(decoded) -> list[float]:
    out: list[float] = []
    for v in decoded[1:]:
        if isinstance(v, tuple):
            out.extend(v)
        elif isinstance(v, float):
            out.append(v)
    return out
