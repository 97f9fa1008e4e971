"""Plant parameters: frozen, validated dataclasses with a flat ROS 2 parameter mapping.

Defaults cite the paper (Table 1, eq (17), Table 4, Sec. 5); where it is silent the choice is
justified in docs/model.md. Flat names are dotted ROS 2 parameter names (``inner.inertia``,
``motor.azimuth.resistance``, ...), values float/int/bool/str/list[float] only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
from gimbal_common.paramfile import ParameterError, flatten, read_ros_params, unflatten

__all__ = [
    "GimbalBodyParams", "InertiaTensor", "InitialState", "IntegratorParams", "MotorParams",
    "ParameterError", "PlantParams", "flatten", "load_plant_params", "unflatten",
]  # fmt: skip


def _real(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(name, f"must be a number, got {type(value).__name__} {value!r}")
    if not math.isfinite(value):
        raise ParameterError(name, f"must be finite, got {value!r}")
    return float(value)


def _positive(name: str, value: object) -> float:
    v = _real(name, value)
    if v <= 0.0:
        raise ParameterError(name, f"must be > 0, got {v!r}")
    return v


def _non_negative(name: str, value: object) -> float:
    v = _real(name, value)
    if v < 0.0:
        raise ParameterError(name, f"must be >= 0, got {v!r}")
    return v


def _angle(name: str, value: object) -> float:
    v = _real(name, value)
    if abs(v) > 2.0 * math.pi:
        raise ParameterError(name, f"is an angle in rad and must lie in [-2 pi, 2 pi], got {v!r} (degrees?)")
    return v


@dataclass(frozen=True)
class InertiaTensor:
    """Symmetric inertia tensor about the pivot, kg m^2: (xx, yy, zz, xy, xz, yz) in the body frame.

    Inner gimbal A: (A_r, A_e, A_d, A_re, A_rd, A_de); outer gimbal B: (B_n, B_e, B_k, B_ne, B_nk, B_ke),
    entries as in eq (3) (the products enter the tensor with a plus sign).
    """

    xx: float
    yy: float
    zz: float
    xy: float = 0.0
    xz: float = 0.0
    yz: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            _real(f.name, getattr(self, f.name))
        check_inertia("", self.matrix())

    def matrix(self) -> np.ndarray:
        return np.array(
            [[self.xx, self.xy, self.xz], [self.xy, self.yy, self.yz], [self.xz, self.yz, self.zz]]
        )

    def as_list(self) -> list[float]:
        return [self.xx, self.yy, self.zz, self.xy, self.xz, self.yz]

    @classmethod
    def from_list(cls, name: str, value: object) -> InertiaTensor:
        """From 6 numbers (xx, yy, zz, xy, xz, yz) or a row-major 3x3 (9 numbers, must be symmetric)."""
        if not isinstance(value, list | tuple) or len(value) not in (6, 9):
            raise ParameterError(
                name, "must be a list of 6 numbers [xx, yy, zz, xy, xz, yz] or 9 (row-major 3x3)"
            )
        v = [_real(f"{name}[{i}]", x) for i, x in enumerate(value)]
        if len(v) == 9:
            m = np.array(v).reshape(3, 3)
            if not np.allclose(m, m.T, rtol=0.0, atol=1e-12 * max(1.0, float(np.abs(m).max()))):
                raise ParameterError(name, "3x3 inertia tensor must be symmetric")
            v = [m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[0, 2], m[1, 2]]
        try:
            return cls(*v)
        except ParameterError as e:
            raise ParameterError(name, e.rule) from None


def check_inertia(name: str, m: np.ndarray) -> None:
    """Refuse a tensor that is not symmetric positive definite or whose principal moments break
    the triangle inequality (I1 <= I2 + I3, which every real mass distribution satisfies)."""
    label = name or "inertia"
    if not np.allclose(m, m.T, rtol=0.0, atol=1e-15):
        raise ParameterError(label, "inertia tensor must be symmetric")
    p = np.linalg.eigvalsh(m)
    if p[0] <= 0.0:
        raise ParameterError(
            label, f"inertia tensor must be positive definite (principal moments {p.tolist()})"
        )
    tol = 1e-12 * float(p.sum())
    if p[2] > p[0] + p[1] + tol:
        raise ParameterError(
            label, f"principal moments {p.tolist()} break the triangle inequality I3 <= I1 + I2"
        )


@dataclass(frozen=True)
class GimbalBodyParams:
    """One gimbal: its inertia about the pivot (motor rotor excluded), mass and static unbalance (eq (15))."""

    inertia: InertiaTensor
    mass: float = 1.0  # kg: the paper's disc M = 1 kg (Sec. 5), used for both gimbals
    cg_offset: float = 0.00076  # m: R_EL = R_AZ, Table 4 (printed "deg": units swapped)
    cg_angle: float = 0.0001  # rad: theta_EL = theta_AZ, Table 4 (printed "m": units swapped)

    def __post_init__(self) -> None:
        if not isinstance(self.inertia, InertiaTensor):
            raise ParameterError("inertia", "must be an InertiaTensor")
        _non_negative("mass", self.mass)
        _non_negative("cg_offset", self.cg_offset)
        _angle("cg_angle", self.cg_angle)


@dataclass(frozen=True)
class MotorParams:
    """Armature-controlled DC motor, Table 1 (Northrop Grumman), eq (17)."""

    resistance: float = 4.5  # ohm, R_a
    inductance: float = 0.003  # H, L_a
    torque_constant: float = 0.85  # N m / A, K_TM
    back_emf_constant: float = 0.85  # V s / rad, K_e
    rotor_inertia: float = 0.0017  # kg m^2, J_m, added to the body it turns about its axis
    viscous_friction: float = 0.0  # N m s / rad (a_m = 0, Table 1)
    coulomb_friction: float = 0.0  # N m (paper: none)
    coulomb_smoothing_rate: float = 0.001  # rad/s: T_c tanh(q_dot / this)
    voltage_limit: float = 27.0  # V: nominal voltage u_a, Table 1; applied voltage clipped to +-this
    current_limit: float = 0.0  # A: drive current limit (voltage foldback); 0 = none

    def __post_init__(self) -> None:
        for name in ("resistance", "inductance", "torque_constant", "back_emf_constant", "voltage_limit"):
            _positive(name, getattr(self, name))
        for name in ("rotor_inertia", "viscous_friction", "coulomb_friction", "current_limit"):
            _non_negative(name, getattr(self, name))
        _positive("coulomb_smoothing_rate", self.coulomb_smoothing_rate)


@dataclass(frozen=True)
class InitialState:
    """Initial joint state (rad, rad/s); currents and LOS angles start at zero."""

    azimuth: float = 0.0
    elevation: float = 0.0
    azimuth_rate: float = 0.0
    elevation_rate: float = 0.0

    def __post_init__(self) -> None:
        _angle("azimuth", self.azimuth)
        _angle("elevation", self.elevation)
        _real("azimuth_rate", self.azimuth_rate)
        _real("elevation_rate", self.elevation_rate)


@dataclass(frozen=True)
class IntegratorParams:
    """Exponential RK4 (ETDRK4) substeps per control step."""

    substeps: int = 1

    def __post_init__(self) -> None:
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) or self.substeps < 1:
            raise ParameterError("substeps", f"must be an integer >= 1, got {self.substeps!r}")


def _default_inner() -> GimbalBodyParams:
    # disc M = 1 kg, r = 0.14 m: J_L = 0.0098 about e (Sec. 5); see docs/model.md for r, d and products
    return GimbalBodyParams(InertiaTensor(0.0062, 0.0098, 0.0062, 2.0e-4, 1.0e-4, 0.0))


def _default_outer() -> GimbalBodyParams:
    # B_k chosen so that J_eq(0) = B_k + J_m + A_d = 0.0115 (eq (17)); see docs/model.md
    return GimbalBodyParams(InertiaTensor(0.0040, 0.0030, 0.0036, 1.0e-4, 2.0e-4, 1.5e-4))


@dataclass(frozen=True)
class PlantParams:
    inner: GimbalBodyParams = field(default_factory=_default_inner)
    outer: GimbalBodyParams = field(default_factory=_default_outer)
    motor_azimuth: MotorParams = field(default_factory=MotorParams)
    motor_elevation: MotorParams = field(default_factory=MotorParams)
    initial: InitialState = field(default_factory=InitialState)
    integrator: IntegratorParams = field(default_factory=IntegratorParams)

    def __post_init__(self) -> None:
        a, b = self.body_inertias()
        check_inertia("inner.inertia (with motor.elevation.rotor_inertia about e)", a)
        check_inertia("outer.inertia (with motor.azimuth.rotor_inertia about k)", b)

    def body_inertias(self) -> tuple[np.ndarray, np.ndarray]:
        """Full body tensors for the dynamics: rotor inertia J_m added about e (A) and about k (B)."""
        a = self.inner.inertia.matrix()
        a[1, 1] += self.motor_elevation.rotor_inertia
        b = self.outer.inertia.matrix()
        b[2, 2] += self.motor_azimuth.rotor_inertia
        return a, b

    # --- flat ROS 2 parameter mapping -------------------------------------------------------
    def to_flat(self) -> dict[str, object]:
        out: dict[str, object] = {}
        for body_name, body in (("inner", self.inner), ("outer", self.outer)):
            out[f"{body_name}.inertia"] = body.inertia.as_list()
            for f in fields(GimbalBodyParams):
                if f.name != "inertia":
                    out[f"{body_name}.{f.name}"] = getattr(body, f.name)
        for axis, motor in (("azimuth", self.motor_azimuth), ("elevation", self.motor_elevation)):
            for f in fields(MotorParams):
                out[f"motor.{axis}.{f.name}"] = getattr(motor, f.name)
        for f in fields(InitialState):
            out[f"initial.{f.name}"] = getattr(self.initial, f.name)
        out["integrator.substeps"] = self.integrator.substeps
        return out

    @classmethod
    def from_flat(cls, d: dict[str, object], source: str = "<dict>") -> PlantParams:
        """Build from dotted names; missing keys take defaults, unknown keys are refused."""
        if not isinstance(d, dict):
            raise ParameterError("<root>", "parameters must be a mapping of dotted names to values", source)
        defaults = cls().to_flat()
        unknown = sorted(k for k in d if k not in defaults)
        if unknown:
            raise ParameterError(
                unknown[0], f"unknown parameter (known: {', '.join(sorted(defaults))})", source
            )
        v = {**defaults, **d}

        def build(prefix: str, ctor: Any, **kw: object) -> Any:
            try:
                return ctor(**kw)
            except ParameterError as e:
                raise ParameterError(f"{prefix}.{e.field}", e.rule, source) from None

        def body(name: str) -> GimbalBodyParams:
            try:
                inertia = InertiaTensor.from_list(f"{name}.inertia", v[f"{name}.inertia"])
            except ParameterError as e:
                raise ParameterError(e.field, e.rule, source) from None
            kw = {f.name: v[f"{name}.{f.name}"] for f in fields(GimbalBodyParams) if f.name != "inertia"}
            return build(name, GimbalBodyParams, inertia=inertia, **kw)

        def motor(axis: str) -> MotorParams:
            kw = {f.name: v[f"motor.{axis}.{f.name}"] for f in fields(MotorParams)}
            return build(f"motor.{axis}", MotorParams, **kw)

        parts = dict(
            inner=body("inner"),
            outer=body("outer"),
            motor_azimuth=motor("azimuth"),
            motor_elevation=motor("elevation"),
            initial=build(
                "initial", InitialState, **{f.name: v[f"initial.{f.name}"] for f in fields(InitialState)}
            ),
            integrator=build("integrator", IntegratorParams, substeps=v["integrator.substeps"]),
        )
        try:
            return cls(**parts)
        except ParameterError as e:
            raise ParameterError(e.field, e.rule, source) from None

    # nested form (docs/architecture.md names): {"inner": {"inertia": [...]}, "motor": {"azimuth": {...}}}
    def to_dict(self) -> dict[str, object]:
        return unflatten(self.to_flat())

    @classmethod
    def from_dict(cls, d: dict[str, object], source: str = "<dict>") -> PlantParams:
        return cls.from_flat(flatten(d), source)


def load_plant_params(path: str | Path) -> PlantParams:
    """Read a ROS 2 parameter YAML: ``<node name or /**>: {ros__parameters: {...nested...}}``.

    Parameters outside the plant model (e.g. the node's ``mode``) are not accepted here; a node
    strips its own keys before calling ``PlantParams.from_flat``. An empty file gives the defaults.
    """
    return PlantParams.from_flat(read_ros_params(path, empty_ok=True), str(path))
