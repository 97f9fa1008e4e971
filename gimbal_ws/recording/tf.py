"""/tf, /tf_static and /robot_description of the gimbal, as CDR bytes, derived from the joint states.

tf2_msgs has no wheel for this venv, so there is no Python class (and no DDS type support) for
``tf2_msgs/msg/TFMessage``: its definition (one line, ``geometry_msgs/TransformStamped[]
transforms``, as in ROS 2 Jazzy's tf2_msgs) is held in ``msgdefs.LOCAL_DEFINITIONS`` and its CDR is
written here with ``struct``. The recorder and the engine write /tf for every
``/gimbal/joint_states`` message (same stamp), and /tf_static and /robot_description once at the
first; the Foxglove bridge serves the same bytes live. The topics, their types and which are
latched: ``gimbal_common.ros.ports.DERIVED``. On a stock ROS 2 install,
robot_state_publisher fed the same URDF (``gimbal-ws up`` prints where) and /gimbal/joint_states
publishes the same transforms over DDS.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

from gimbal_common.ros.topics import ROBOT_DESCRIPTION, TF, TF_STATIC
from gimbal_plant.urdf import STATIC_ROTATION, joint_rotations

TF_DEFINITION = "geometry_msgs/TransformStamped[] transforms\n"
_LE = b"\x00\x01\x00\x00"

Transform = tuple[str, str, Sequence[float], Sequence[float]]  # parent, child, xyz, quaternion xyzw


class _Cdr:
    """Little-endian XCDR1 with alignment relative to the end of the encapsulation header."""

    def __init__(self) -> None:
        self.buf = bytearray()

    def align(self, n: int) -> None:
        self.buf += bytes(-len(self.buf) % n)

    def u32(self, v: int) -> None:
        self.align(4)
        self.buf += struct.pack("<I", v)

    def i32(self, v: int) -> None:
        self.align(4)
        self.buf += struct.pack("<i", v)

    def string(self, s: str) -> None:
        data = s.encode() + b"\x00"
        self.u32(len(data))
        self.buf += data

    def f64(self, *values: float) -> None:
        self.align(8)
        self.buf += struct.pack(f"<{len(values)}d", *values)


def tf_message(t_ns: int, transforms: Sequence[Transform]) -> bytes:
    """tf2_msgs/TFMessage: every transform stamped ``t_ns``."""
    w = _Cdr()
    w.u32(len(transforms))
    for parent, child, xyz, quat in transforms:
        w.i32(t_ns // 1_000_000_000)
        w.u32(t_ns % 1_000_000_000)
        w.string(parent)
        w.string(child)
        w.f64(*map(float, xyz), *map(float, quat))
    return _LE + bytes(w.buf)


def string_message(text: str) -> bytes:
    """std_msgs/String."""
    w = _Cdr()
    w.string(text)
    return _LE + bytes(w.buf)


def joint_tf(t_ns: int, eta: float, eps: float) -> bytes:
    """/tf: base → gimbal_outer (azimuth η) → gimbal_inner (elevation ε)."""
    q_outer, q_inner = joint_rotations(eta, eps)
    zero = (0.0, 0.0, 0.0)
    return tf_message(
        t_ns, [("base", "gimbal_outer", zero, q_outer), ("gimbal_outer", "gimbal_inner", zero, q_inner)]
    )


def static_tf(t_ns: int) -> bytes:
    """/tf_static: base_link (FLU) → base (the paper's FRD frame P)."""
    return tf_message(t_ns, [("base_link", "base", (0.0, 0.0, 0.0), STATIC_ROTATION)])


def joint_angles(joint_state: tuple) -> tuple[float, float] | None:
    """(η, ε) from a decoded JointState (``wire.read_joint_state``); None without both joints."""
    _t, names, position, _velocity, _effort = joint_state
    try:
        return position[names.index("azimuth")], position[names.index("elevation")]
    except (ValueError, IndexError):
        return None


class TfDeriver:
    """Turns each /gimbal/joint_states CDR into the derived messages to write with it:
    ``[(topic, cdr), ...]`` (/tf_static and /robot_description ahead of the first /tf)."""

    def __init__(self, urdf: str) -> None:
        self.urdf = urdf
        self.started = False

    def on_joint_states(self, cdr: bytes) -> list[tuple[str, bytes, int]]:
        from gimbal_common.ros import wire

        try:
            decoded = wire.read_joint_state(cdr)
        except wire.WireError:
            return []
        angles = joint_angles(decoded)
        if angles is None:
            return []
        t_ns = decoded[0]
        out = []
        if not self.started:
            self.started = True
            out += [(TF_STATIC, static_tf(t_ns), t_ns), (ROBOT_DESCRIPTION, string_message(self.urdf), t_ns)]
        out.append((TF, joint_tf(t_ns, *angles), t_ns))
        return out


def urdf_from_metadata(metadata: dict | None) -> str:
    """The URDF of a run's plant (its resolved parameters in the metadata), else of the defaults."""
    import json

    from gimbal_plant.params import PlantParams
    from gimbal_plant.urdf import gimbal_urdf

    params = None
    text = ((metadata or {}).get("parameters") or {}).get("plant")
    if text:
        flat = json.loads(text)
        known = PlantParams().to_flat()
        try:
            params = PlantParams.from_flat({k: v for k, v in flat.items() if k in known})
        except ValueError:
            params = None
    return gimbal_urdf(params)
