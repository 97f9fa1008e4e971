"""The one run-data schema: what a run's traces hold, where each field is on the wire, what a run is.

Every reader and writer of run data derives from these tables instead of keeping its own copy:
the engine fills ``RunTraces`` (one array per ``TraceField``, ``len(columns)`` wide), the recording
encodes each topic's messages from the fields whose ``source`` names that topic
(``gimbal_ws.recording.bulk``), the loader decodes them back through the same table, and metrics,
plots and figures pick a channel's column with ``column(field, channel)``.

- ``TraceField``: a trace array: its columns, unit, and ``source`` (topic + message slice), or no
  source for the time axis.
- ``Slice``: where a field's columns are in a message, named by field path and derived from the
  message shapes of ``gimbal_common.ros.wire``: for the stamped types (Vector3Stamped,
  TwistStamped, AccelStamped, Imu: every field after the Header is float64) the indices of those
  paths among the float64 values after the Header (``wire.STAMPED``); for a JointState the array
  (one of ``wire.JOINT_ARRAYS``) and the joint name of each column.
- ``RunMeta``: the run's typed metadata (scenario, loop, kind rate/angle, time mode, engine, dt),
  parsed once from the MCAP ``run`` record or a ``RunConfig``; ``kind`` is read, never inferred.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from gimbal_common.names import CHANNELS
from gimbal_common.ros import wire
from gimbal_common.ros.ports import (
    RECORDED,
    STEP_TOPIC,  # noqa: F401 (re-exported)
)
from gimbal_common.ros.topics import (  # noqa: F401 (re-exported: the topic names, one home)
    BASE_ACCEL,
    BASE_TWIST,
    CLOCK,
    CMD_LOS_ANGLE,
    CMD_LOS_RATE,
    DISTURBANCE,
    GYRO,
    JOINT_STATES,
    JOINTS,
    LOS_ANGLE,
    LOS_RATE,
    MOTOR_CURRENT,
    MOTOR_JOINTS,
    MOTOR_VOLTAGE,
)
from gimbal_common.timebase import period_s

LOS_COLUMNS = CHANNELS  # LOS commands and angles: Vector3 y, z
RATE_COLUMNS = ("r", "e", "d")  # rates in frame gimbal_inner (A)
JOINT_COLUMNS = JOINTS
BASE_COLUMNS = ("x", "y", "z")  # frame base (P: i, j, k)

# Which column of each column set is a channel's (rates in A: elevation = e, azimuth = d).
_CHANNEL_COLUMN = {
    LOS_COLUMNS: {ch: ch for ch in CHANNELS},
    RATE_COLUMNS: {"elevation": "e", "azimuth": "d"},
    JOINT_COLUMNS: {ch: ch for ch in CHANNELS},  # each channel is driven by its joint of that name
}


@dataclass(frozen=True)
class Slice:
    """Where a trace field's columns are in a message of ``topic``.

    Stamped types: ``keys`` are indices into the float64 values after the Header (``wire.STAMPED``:
    Vector3Stamped x, y, z = 0, 1, 2; Twist/AccelStamped linear x..z = 0..2, angular x..z = 3..5;
    Imu angular_velocity = 13..15, after the orientation and its covariance). JointState: ``array``
    is position, velocity or effort and ``keys`` the joint name of each column."""

    topic: str
    keys: tuple[Any, ...]
    array: str | None = None  # JointState array; None for the stamped types
    text: str = ""  # the slice as a reader sees it, e.g. "vector.y, vector.z"


@dataclass(frozen=True)
class TraceField:
    name: str
    columns: tuple[str, ...]
    unit: str
    description: str
    source: Slice | None

    @property
    def width(self) -> int:
        return len(self.columns)


def _floats(topic: str, *paths: str) -> Slice:
    """The float64 values at these field paths of ``topic``'s stamped type."""
    floats = wire.STAMPED[RECORDED[topic]].floats
    return Slice(topic, tuple(floats.index(p) for p in paths), None, ", ".join(paths))


def _vec(topic: str, axes: str) -> Slice:
    return _floats(topic, *(f"vector.{a}" for a in axes))


def _joint(topic: str, array: str, names: tuple[str, ...]) -> Slice:
    if RECORDED[topic] != wire.JOINT_STATE_TYPE or array not in wire.JOINT_ARRAYS:
        raise ValueError(f"{topic}: no JointState array {array!r}")
    return Slice(topic, names, array, ", ".join(f"{array}[{n}]" for n in names))


FIELDS: tuple[TraceField, ...] = (
    TraceField("t", (), "s", "simulation time of step k", None),
    TraceField("cmd_los_rate", LOS_COLUMNS, "rad/s", "commanded inertial LOS rate", _vec(CMD_LOS_RATE, "yz")),
    TraceField("cmd_los_angle", LOS_COLUMNS, "rad", "commanded LOS angle", _vec(CMD_LOS_ANGLE, "yz")),
    TraceField(
        "los_rate",
        RATE_COLUMNS,
        "rad/s",
        "true inertial rate of the inner gimbal in A",
        _vec(LOS_RATE, "xyz"),
    ),
    TraceField("los_angle", LOS_COLUMNS, "rad", "integrated inertial LOS angle", _vec(LOS_ANGLE, "yz")),
    TraceField(
        "gyro",
        RATE_COLUMNS,
        "rad/s",
        "gyro-measured rate",
        _floats(GYRO, "angular_velocity.x", "angular_velocity.y", "angular_velocity.z"),
    ),
    TraceField(
        "joint_position", JOINT_COLUMNS, "rad", "joint angles η, ε", _joint(JOINT_STATES, "position", JOINTS)
    ),
    TraceField(
        "joint_velocity",
        JOINT_COLUMNS,
        "rad/s",
        "relative joint rates η̇, ε̇",
        _joint(JOINT_STATES, "velocity", JOINTS),
    ),
    TraceField("motor_torque", JOINT_COLUMNS, "N m", "motor torque", _joint(JOINT_STATES, "effort", JOINTS)),
    TraceField(
        "motor_position",
        JOINT_COLUMNS,
        "rad",
        "rotor angles, motor side of a structural mode (NaN without one)",
        _joint(JOINT_STATES, "position", MOTOR_JOINTS),
    ),
    TraceField(
        "motor_velocity",
        JOINT_COLUMNS,
        "rad/s",
        "rotor rates relative to their carriers (structural mode)",
        _joint(JOINT_STATES, "velocity", MOTOR_JOINTS),
    ),
    TraceField(
        "shaft_torque",
        JOINT_COLUMNS,
        "N m",
        "the shafts' torques on the payloads (structural mode)",
        _joint(JOINT_STATES, "effort", MOTOR_JOINTS),
    ),
    TraceField(
        "motor_current", JOINT_COLUMNS, "A", "armature current", _joint(MOTOR_CURRENT, "effort", JOINTS)
    ),
    TraceField(
        "voltage", JOINT_COLUMNS, "V", "armature voltage command", _joint(MOTOR_VOLTAGE, "effort", JOINTS)
    ),
    TraceField(
        "disturbance_dynamic",
        JOINT_COLUMNS,
        "N m",
        "cross-coupling / dynamic-unbalance torque",
        _joint(DISTURBANCE, "effort", ("azimuth/dynamic", "elevation/dynamic")),
    ),
    TraceField(
        "disturbance_static",
        JOINT_COLUMNS,
        "N m",
        "static-unbalance torque (eq 15)",
        _joint(DISTURBANCE, "effort", ("azimuth/static", "elevation/static")),
    ),
    TraceField(
        "base_omega",
        BASE_COLUMNS,
        "rad/s",
        "base inertial angular rate in P",
        _floats(BASE_TWIST, "twist.angular.x", "twist.angular.y", "twist.angular.z"),
    ),
    TraceField(
        "base_omega_dot",
        BASE_COLUMNS,
        "rad/s^2",
        "derivative of the base angular rate",
        _floats(BASE_ACCEL, "accel.angular.x", "accel.angular.y", "accel.angular.z"),
    ),
    TraceField(
        "base_linear_accel",
        BASE_COLUMNS,
        "m/s^2",
        "base linear acceleration in P",
        _floats(BASE_ACCEL, "accel.linear.x", "accel.linear.y", "accel.linear.z"),
    ),
)

FIELD: dict[str, TraceField] = {f.name: f for f in FIELDS}


def fields_of(topic: str) -> list[TraceField]:
    """The trace fields a message of ``topic`` carries."""
    return [f for f in FIELDS if f.source is not None and f.source.topic == topic]


def traced_topics() -> list[str]:
    """Every topic some trace field comes from, in FIELDS order."""
    out: list[str] = []
    for f in FIELDS:
        if f.source is not None and f.source.topic not in out:
            out.append(f.source.topic)
    return out


def column(field: str, channel: str) -> int:
    """The column of ``field`` that belongs to ``channel`` (elevation or azimuth)."""
    f = FIELD[field]
    try:
        return f.columns.index(_CHANNEL_COLUMN[f.columns][channel])
    except KeyError:
        raise KeyError(f"trace field {field!r} has no {channel!r} column (columns {f.columns})") from None


# ------------------------------------------------------------------------------------ run metadata
KINDS = ("rate", "angle")  # what a run commands and is judged on: LOS rate or LOS angle (tracking)


@dataclass(frozen=True)
class RunMeta:
    """A run's typed metadata (the MCAP ``run`` record, docs/recording.md)."""

    scenario: str = ""
    loop: str = ""  # cascade | traditional
    kind: str = "rate"  # rate | angle
    time_mode: str = "lockstep"  # lockstep | realtime
    engine: str = ""  # graph | core
    dt: float = math.nan  # control period, s
    duration: float = math.nan  # s
    n_steps: int = 0

    @classmethod
    def from_record(cls, run: Mapping[str, Any]) -> RunMeta:
        """From the ``run`` record (values as strings or parsed). Recordings written before the
        record had ``kind`` carried ``mode: tracking`` for angle runs: read as kind angle."""
        kind = str(run.get("kind") or ("angle" if run.get("mode") == "tracking" else "rate"))
        if kind not in KINDS:
            raise ValueError(f"run.kind: expected one of {KINDS}, got {kind!r}")
        dt = run.get("dt")
        if dt is None and run.get("control_rate_hz") not in (None, ""):
            dt = period_s(float(run["control_rate_hz"]))
        return cls(
            scenario=str(run.get("scenario", run.get("name", "")) or ""),
            loop=str(run.get("loop", "") or ""),
            kind=kind,
            time_mode=str(run.get("time_mode", "lockstep") or "lockstep"),
            engine=str(run.get("engine", "") or ""),
            dt=float(dt) if dt is not None else math.nan,
            duration=float(run.get("duration_s", math.nan)),
            n_steps=int(run.get("n_steps", 0) or 0),
        )

    @property
    def judged(self) -> tuple[str, str, str]:
        """(response field, command field, unit) a run of this kind is judged on."""
        if self.kind == "angle":
            return "los_angle", "cmd_los_angle", "rad"
        return "los_rate", "cmd_los_rate", "rad/s"
