"""Scenario file schema, version 1 (pydantic v2). Quantities are parsed to SI on validation.

See docs/scenarios.md for the format. Profiles come in three families that differ only in the
dimension of their quantities: angular rate (rate commands, base rates), angle (angle commands) and
linear acceleration (base acceleration).

Annotations are evaluated as the classes are defined (no ``from __future__ import annotations``):
pydantic then reads types, not strings it would have to compile and evaluate (~165 of them).
"""

import math
from functools import cache
from typing import Annotated, Any, Literal, Self

from gimbal_common.names import BOTH, CHANNELS, LOOP_CHOICES
from gimbal_plant.profiles import KINDS as PROFILE_KINDS
from gimbal_plant.profiles import (
    Constant,
    Ramp,
    RandomPhaseSines,
    Signal,
    Sinusoid,
    Step,
    Sum,
    Tabulated,
)
from pydantic import AfterValidator, BaseModel, BeforeValidator, Field, model_validator
from pydantic.plugin import _loader as pydantic_plugins

from gimbal_common import faults as fault_kinds
from gimbal_ws.scenario import units
from gimbal_ws.scenario.strict import Strict, integer
from gimbal_ws.scenario.units import ANGLE, ANGULAR_RATE, FREQUENCY, LINEAR_ACCEL, TIME, TORQUE, Dim

SCHEMA_VERSION = 1

# pydantic looks for plugins before its first model (every installed distribution's entry points
# read, group "pydantic"): 0.02-0.04 s of CPU in this venv's ~210 distributions, for none (no
# locked package registers one: tests/test_scenario_files.py checks). Marked looked up.
if pydantic_plugins._plugins is None:  # noqa: SLF001 - pydantic is pinned (requirements/*.lock)
    pydantic_plugins._plugins = {}  # noqa: SLF001


def section() -> Any:
    """A section's field: left out, an empty mapping validated by the enclosing model (its own
    defaults), so the section's model needs no validator of its own (pydantic builds one per model
    it instantiates directly: ~0.003 s each, a scenario's first validation builds the whole tree)."""
    return Field(default_factory=dict, validate_default=True)


def _quantity(dim: Dim) -> Any:
    return Annotated[float, BeforeValidator(lambda v: units.to_si(v, dim))]


def _check(rule: str, ok: Any) -> Any:
    def check(v: float) -> float:
        if not ok(v):
            raise ValueError(f"must be {rule}; got {v:g}")
        return v

    return AfterValidator(check)


def _number(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ValueError(f"expected a number; got {type(v).__name__} {v!r}")
    if not math.isfinite(v):
        raise ValueError(f"expected a finite number; got {v!r}")
    return float(v)


Number = Annotated[float, BeforeValidator(_number)]
Time0 = Annotated[_quantity(TIME), _check(">= 0 s", lambda v: v >= 0)]
PositiveTime = Annotated[_quantity(TIME), _check("> 0 s", lambda v: v > 0)]
PositiveFrequency = Annotated[_quantity(FREQUENCY), _check("> 0 Hz", lambda v: v > 0)]
Angle = _quantity(ANGLE)
Seed = Annotated[int, BeforeValidator(integer), _check(">= 0", lambda v: v >= 0)]


@cache
def profile_model(dim: Dim) -> type[BaseModel]:
    """The profile model whose quantities have dimension ``dim`` (slopes: ``dim`` per second)."""
    Q = _quantity(dim)
    Slope = _quantity(units.derivative_dim(dim))

    def with_scale(data: Any, parse, expected, label: str = "unit", of: str = "") -> Any:
        """A table's ``unit``, checked against ``dim``, as its ``scale`` (SI per table unit)."""
        if isinstance(data, dict) and isinstance(data.get("unit"), str) and "scale" not in data:
            got, factor = parse(data["unit"])
            if got != dim:
                raise ValueError(
                    f"wrong {label} {data['unit']!r} ({of}{units.dimension_name(got)}): "
                    f"expected {expected(dim)}"
                )
            data = {**data, "scale": factor}
        return data

    class StepSpec(Strict):
        at: Time0 = 0.0
        from_: Q = Field(0.0, alias="from")
        to: Q

    class RampSpec(Strict):
        start: Time0 = 0.0
        slope: Slope
        end: Time0 | None = None
        initial: Q = 0.0

        @model_validator(mode="after")
        def _end_after_start(self) -> Self:
            if self.end is not None and self.end < self.start:
                raise ValueError(f"end ({self.end:g} s) must not be before start ({self.start:g} s)")
            return self

    class SinusoidSpec(Strict):
        amplitude: Q
        frequency: PositiveFrequency
        phase: Angle = 0.0
        offset: Q = 0.0

    class TableSpec(Strict):
        unit: str
        points: Annotated[list[tuple[Number, Number]], Field(min_length=1)]
        scale: float = 1.0  # SI per table unit, filled in from ``unit``

        @model_validator(mode="before")
        @classmethod
        def _unit(cls, data: Any) -> Any:
            return with_scale(data, units.parse_unit, units.expected)

        @model_validator(mode="after")
        def _increasing(self) -> Self:
            times = [p[0] for p in self.points]
            for k in range(1, len(times)):
                if not times[k] > times[k - 1]:
                    raise ValueError(f"points[{k}]: time {times[k]:g} s must be after {times[k - 1]:g} s")
            return self

    class PsdSpec(Strict):
        """A random signal of this one-sided PSD (gimbal_plant.profiles.RandomPhaseSines)."""

        unit: str
        points: Annotated[list[tuple[Number, Number]], Field(min_length=2)]
        seed: Seed = 0
        resolution: PositiveFrequency = 0.1
        scale: float = 1.0  # SI^2/Hz per table unit, filled in from ``unit``

        @model_validator(mode="before")
        @classmethod
        def _unit(cls, data: Any) -> Any:
            return with_scale(data, units.parse_psd_unit, units.psd_expected, "PSD unit", "of ")

        @model_validator(mode="after")
        def _table(self) -> Self:
            for k, (f, v) in enumerate(self.points):
                if f <= 0 or v < 0:
                    raise ValueError(
                        f"points[{k}]: frequency must be > 0 Hz and PSD >= 0; got [{f:g}, {v:g}]"
                    )
                if k and not f > self.points[k - 1][0]:
                    raise ValueError(
                        f"points[{k}]: frequency {f:g} Hz must be above {self.points[k - 1][0]:g} Hz"
                    )
            top = self.points[-1][0]
            if self.resolution > top:
                raise ValueError(f"resolution {self.resolution:g} Hz is above the table's {top:g} Hz")
            return self

    class Profile(Strict):
        constant: Q | None = None
        step: StepSpec | None = None
        ramp: RampSpec | None = None
        sinusoid: SinusoidSpec | None = None
        sum: Annotated[list[Self], Field(min_length=1)] | None = None
        table: TableSpec | None = None
        psd: PsdSpec | None = None

        @model_validator(mode="before")
        @classmethod
        def _shorthand(cls, data: Any) -> Any:
            # "10 deg/s" or {value: 10, unit: deg/s} is a constant.
            if not isinstance(data, dict) or set(data) == {"value", "unit"}:
                return {"constant": data}
            return data

        @model_validator(mode="after")
        def _exactly_one(self) -> Self:
            kinds = [k for k in PROFILE_KINDS if getattr(self, k) is not None]
            if len(kinds) != 1:
                got = ", ".join(kinds) or "none"
                raise ValueError(f"a profile needs exactly one of {', '.join(PROFILE_KINDS)}; got {got}")
            return self

        def signal(self) -> Signal:
            if self.constant is not None:
                return Constant(self.constant)
            if self.step is not None:
                return Step(self.step.at, self.step.from_, self.step.to)
            if self.ramp is not None:
                r = self.ramp
                return Ramp(r.start, r.slope, r.end, r.initial)
            if self.sinusoid is not None:
                s = self.sinusoid
                return Sinusoid(s.amplitude, s.frequency, s.phase, s.offset)
            if self.sum is not None:
                return Sum(tuple(term.signal() for term in self.sum))
            if self.psd is not None:
                q = self.psd
                return RandomPhaseSines(
                    [pt[0] for pt in q.points], [pt[1] * q.scale for pt in q.points], q.seed, q.resolution
                )
            assert self.table is not None
            tab = self.table
            return Tabulated([p[0] for p in tab.points], [p[1] * tab.scale for p in tab.points])

    Profile.__name__ = Profile.__qualname__ = f"Profile[{units.dimension_name(dim)}]"
    if tuple(Profile.model_fields) != PROFILE_KINDS:
        raise ImportError(
            "gimbal_ws.scenario.schema: the profile keys do not follow gimbal_plant.profiles.KINDS"
        )
    return Profile


RateProfile = profile_model(ANGULAR_RATE)
AngleProfile = profile_model(ANGLE)
AccelProfile = profile_model(LINEAR_ACCEL)
TorqueProfile = profile_model(TORQUE)


class ChannelCommand(Strict):
    rate: RateProfile | None = None  # type: ignore[valid-type]
    angle: AngleProfile | None = None  # type: ignore[valid-type]


class Commands(Strict):
    elevation: ChannelCommand = section()
    azimuth: ChannelCommand = section()


class RateAxes(Strict):
    i: RateProfile | None = None  # type: ignore[valid-type]
    j: RateProfile | None = None  # type: ignore[valid-type]
    k: RateProfile | None = None  # type: ignore[valid-type]


class AccelAxes(Strict):
    i: AccelProfile | None = None  # type: ignore[valid-type]
    j: AccelProfile | None = None  # type: ignore[valid-type]
    k: AccelProfile | None = None  # type: ignore[valid-type]


class JointTorques(Strict):
    """External disturbance torque on each joint (N m, about the joint's motor axis: k for azimuth,
    e for elevation), added to the plant's joint torque; sampled at each step and held over it."""

    azimuth: TorqueProfile | None = None  # type: ignore[valid-type]
    elevation: TorqueProfile | None = None  # type: ignore[valid-type]


def _unit_of(dim: Dim) -> Any:
    def check(unit: str) -> str:
        got, _ = units.parse_unit(unit)
        if got != dim:
            name = units.dimension_name(got)
            raise ValueError(f"wrong unit {unit!r} ({name}): expected {units.expected(dim)}")
        return unit

    return Annotated[str, AfterValidator(check)]


class Replay(Strict):
    """A recorded IMU log: CSV (columns in docs/scenarios.md) or an MCAP sensor_msgs/Imu topic."""

    csv: str | None = None
    mcap: str | None = None
    topic: str | None = None
    frame: Literal["frd", "flu"] = "frd"
    start: Time0 = 0.0  # skip this much of the log
    angular_velocity_unit: _unit_of(ANGULAR_RATE) = "rad/s"  # CSV only
    linear_acceleration_unit: _unit_of(LINEAR_ACCEL) = "m/s^2"  # CSV only

    @model_validator(mode="after")
    def _one_source(self) -> Self:
        if (self.csv is None) == (self.mcap is None):
            raise ValueError("a replay needs exactly one of 'csv' or 'mcap'")
        if self.mcap is not None and not self.topic:
            raise ValueError("an mcap replay needs 'topic' (a sensor_msgs/msg/Imu topic)")
        if self.csv is not None and self.topic is not None:
            raise ValueError("'topic' is only for mcap replays")
        return self


class Base(Strict):
    angular_rate: RateAxes = section()
    linear_accel: AccelAxes = section()
    replay: Replay | None = None

    @model_validator(mode="after")
    def _replay_alone(self) -> Self:
        given = [getattr(axes, a) for axes in (self.angular_rate, self.linear_accel) for a in "ijk"]
        if self.replay is not None and any(p is not None for p in given):
            raise ValueError("'replay' gives the rates and accelerations: remove angular_rate/linear_accel")
        return self


OverrideValue = Any


class Overrides(Strict):
    """Flat ROS parameter names (``motor.R``) or nested mappings of them, per core package."""

    plant: dict[str, OverrideValue] = {}
    gyro: dict[str, OverrideValue] = {}
    pickoff: dict[str, OverrideValue] = {}
    controller: dict[str, OverrideValue] = {}


def _delays(axes: tuple[str, ...]) -> Any:
    """A transport delay given once for every axis of ``axes`` or as a mapping per axis (axes left
    out: none), each a time or a number of samples (units.to_delay): {axis: (value, unit)}."""

    def parse(v: Any) -> dict[str, tuple[float, str]]:
        if isinstance(v, dict) and set(v) != {"value", "unit"}:
            unknown = [str(k) for k in v if k not in axes]
            if unknown:
                raise ValueError(f"unknown axis {', '.join(map(repr, unknown))}: expected {', '.join(axes)}")
            out = {}
            for axis in axes:
                if axis in v:
                    try:
                        out[axis] = units.to_delay(v[axis])
                    except units.UnitError as exc:
                        raise ValueError(f"{axis}: {exc}") from None
            return out
        d = units.to_delay(v)
        return dict.fromkeys(axes, d)

    return Annotated[dict[str, tuple[float, str]], BeforeValidator(parse)]


GYRO_AXES = ("r", "e", "d")


class Delays(Strict):
    """Transport delays (docs/model.md#transport-delays), each a whole number of control periods: the
    gyro's output per axis, the pick-off's reading and the drive's voltage per joint."""

    gyro: _delays(GYRO_AXES) | None = None  # type: ignore[valid-type]
    pickoff: _delays(CHANNELS) | None = None  # type: ignore[valid-type]
    voltage: _delays(CHANNELS) | None = None  # type: ignore[valid-type]


class Seeds(Strict):
    gyro: Seed = 0
    pickoff: Seed = 0


Channel = Literal[CHANNELS]  # a tuple subscript: Literal[each channel]


class MetricSettings(Strict):
    channels: Annotated[list[Channel], Field(min_length=1)] = list(CHANNELS)
    settling_band: Annotated[Number, _check("in (0, 1)", lambda v: 0 < v < 1)] = 0.02
    steady_state_window: Annotated[Number, _check("in (0, 1]", lambda v: 0 < v <= 1)] = 0.1
    jitter_window: Annotated[Number, _check("in (0, 1]", lambda v: 0 < v <= 1)] = 0.5


Rate = _quantity(ANGULAR_RATE)
PositiveRate = Annotated[Rate, _check("> 0 rad/s", lambda v: v > 0)]
FaultKind = Literal[fault_kinds.KINDS]  # a tuple subscript: Literal[each kind]
# which optional fields each kind takes (and needs): docs/scenarios.md#faults
FAULT_FIELDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {  # kind -> (required, allowed)
    "gyro_stuck": ((), ()),
    "gyro_bias": (("bias",), ("bias",)),
    "gyro_noise": (("sigma",), ("sigma", "seed")),
    "pickoff_failure": ((), ()),
    "motor_open": ((), ("joints",)),
    "command_loss": ((), ("joints",)),
    "gyro_dropout": ((), ()),
    "stuck_rotor": ((), ("joints",)),
    "node_kill": (("node",), ("node",)),
}
OPTIONAL_FAULT_FIELDS = ("bias", "sigma", "seed", "joints", "node")


class FaultSpec(Strict):
    """One fault: what fails (``kind``), from ``at`` for ``duration`` (none: to the end)."""

    kind: FaultKind
    at: Time0
    duration: PositiveTime | None = None
    bias: Annotated[list[Rate], Field(min_length=3, max_length=3)] | None = None  # r, e, d
    sigma: PositiveRate | None = None
    seed: Seed | None = None
    joints: Annotated[list[Channel], Field(min_length=1)] | None = None
    node: Literal[fault_kinds.KILLABLE] | None = None

    @model_validator(mode="after")
    def _fields_of_kind(self) -> Self:
        required, allowed = FAULT_FIELDS[self.kind]
        for name in OPTIONAL_FAULT_FIELDS:
            given = getattr(self, name) is not None
            if given and name not in allowed:
                raise ValueError(f"'{name}' is not a field of a {self.kind} fault")
            if not given and name in required:
                raise ValueError(f"a {self.kind} fault needs '{name}'")
        if self.kind == "node_kill" and self.duration is not None:
            raise ValueError("a node_kill has no duration (the node stays dead)")
        return self

    def to_spec(self) -> dict[str, Any]:
        """gimbal_common.faults.Fault's spec (SI)."""
        return {
            "kind": self.kind, "start": self.at, "duration": self.duration,
            "joints": list(self.joints or ("azimuth", "elevation")),
            "bias": list(self.bias or (0.0, 0.0, 0.0)), "sigma": self.sigma or 0.0,
            "seed": self.seed or 0, "node": self.node or "",
        }  # fmt: skip


class ScenarioSpec(Strict):
    version: Literal[1]
    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]+$", min_length=1, max_length=100)]
    description: str = ""
    duration: PositiveTime
    control_rate: PositiveFrequency = 1000.0
    loop: Literal[LOOP_CHOICES] = BOTH
    mode: Literal["stabilization", "tracking"] = "stabilization"
    inner_feedback: Literal["inertial", "relative"] | None = None
    # locked: the gimbal starts at rest relative to the base (LOS turning with it);
    # stabilized: the joints start counter-rotating so the LOS is inertially still at t = 0.
    start: Literal["locked", "stabilized"] = "locked"
    commands: Commands = section()
    base: Base = section()
    disturbance_torque: JointTorques = section()
    overrides: Overrides = section()
    delays: Delays = section()
    seeds: Seeds = section()
    metrics: MetricSettings = section()
    faults: list[FaultSpec] = []
    # the RMS LOS jitter each axis must stay within (gimbal-ws budget, docs/budget.md)
    requirement: Annotated[Angle, _check("> 0 rad", lambda v: v > 0)] | None = None
