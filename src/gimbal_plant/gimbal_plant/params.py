"""Plant parameters: frozen, validated dataclasses with a flat ROS 2 parameter mapping.

Declared with the common parameter system (``gimbal_common.params``: ``param``/``nested``, errors
that name the field). Defaults cite the paper (Table 1, eq (17), Table 4, Sec. 5); where it is
silent the choice is justified in docs/model.md. Flat names are dotted ROS 2 parameter names
(``inner.inertia``, ``motor.azimuth.resistance``, ...), values float/int/bool/str/list[float] only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from gimbal_common.params import FlatParams, ParameterError, check_number, nested, param

__all__ = [
    "CableParams", "GimbalBodyParams", "InertiaTensor", "InitialState", "IntegratorParams",
    "JointLimitParams", "MotorParams", "ParameterError", "PlantParams", "StructureParams",
    "load_plant_params",
]  # fmt: skip


@dataclass(frozen=True)
class InertiaTensor:
    """Symmetric inertia tensor about the pivot, kg m^2: (xx, yy, zz, xy, xz, yz) in the body frame.

    Inner gimbal A: (A_r, A_e, A_d, A_re, A_rd, A_de); outer gimbal B: (B_n, B_e, B_k, B_ne, B_nk, B_ke),
    entries as in eq (3) (the products enter the tensor with a plus sign). A value type: one ROS
    parameter (a list of 6 numbers, or 9 row-major) of a ``GimbalBodyParams``.
    """

    xx: float
    yy: float
    zz: float
    xy: float = 0.0
    xz: float = 0.0
    yz: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            check_number(f.name, getattr(self, f.name))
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
        v = [check_number(f"{name}[{i}]", x) for i, x in enumerate(value)]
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
class GimbalBodyParams(FlatParams):
    """One gimbal: its inertia about the pivot (motor rotor excluded), mass and static unbalance (eq (15))."""

    inertia: InertiaTensor = param(parse=InertiaTensor.from_list, export=InertiaTensor.as_list)
    mass: float = param(1.0, rule="nonnegative", doc="kg: the paper's disc M = 1 kg (Sec. 5), both gimbals")
    cg_offset: float = param(
        0.00076, rule="nonnegative", doc='m: R_EL = R_AZ, Table 4 (printed "deg": units swapped)'
    )
    cg_angle: float = param(
        0.0001, rule="angle", doc='rad: theta_EL = theta_AZ, Table 4 (printed "m": units swapped)'
    )


@dataclass(frozen=True)
class MotorParams(FlatParams):
    """Armature-controlled DC motor, Table 1 (Northrop Grumman), eq (17)."""

    resistance: float = param(4.5, rule="positive", doc="ohm, R_a")
    inductance: float = param(0.003, rule="positive", doc="H, L_a")
    torque_constant: float = param(0.85, rule="positive", doc="N m / A, K_TM")
    back_emf_constant: float = param(0.85, rule="positive", doc="V s / rad, K_e")
    rotor_inertia: float = param(
        0.0017, rule="nonnegative", doc="kg m^2, J_m, added to the body it turns about its axis"
    )
    viscous_friction: float = param(0.0, rule="nonnegative", doc="N m s / rad (a_m = 0, Table 1)")
    coulomb_friction: float = param(0.0, rule="nonnegative", doc="N m (paper: none)")
    coulomb_smoothing_rate: float = param(0.001, rule="positive", doc="rad/s: T_c tanh(q_dot / this)")
    voltage_limit: float = param(
        27.0, rule="positive", doc="V: nominal voltage u_a, Table 1; applied voltage clipped to +-this"
    )
    current_limit: float = param(
        0.0, rule="nonnegative", doc="A: drive current limit (voltage foldback); 0 = none"
    )
    voltage_delay_samples: int = param(
        0, rule="nonnegative", doc="control periods: the drive's transport delay (amplifier, PWM)"
    )


@dataclass(frozen=True)
class JointLimitParams(FlatParams):
    """A joint's mechanical travel and its hard stops: a one-sided spring-damper past +-travel
    (gimbal_plant.kernels.stop_torque; the model and its stability bound in docs/model.md)."""

    travel: float = param(0.0, rule="nonnegative", doc="rad: stops at +-this; 0 = none (continuous joint)")
    stop_stiffness: float = param(400.0, rule="positive", doc="N m / rad, k of the stop")
    stop_damping: float = param(2.0, rule="nonnegative", doc="N m s / rad, c of the stop (pushes only)")


@dataclass(frozen=True)
class CableParams(FlatParams):
    """The cable restraint about a joint: the cables and slip-ring harness crossing it act as a linear
    spring about a neutral angle and a viscous damper (gimbal_plant.kernels.cable_torque,
    docs/model.md#cable-restraint). Off (0, 0) by default: the paper's gimbal has none."""

    stiffness: float = param(0.0, rule="nonnegative", doc="N m / rad, k of the cable spring; 0 = none")
    damping: float = param(0.0, rule="nonnegative", doc="N m s / rad, c of the cable damper; 0 = none")
    neutral: float = param(0.0, rule="angle", doc="rad, the joint angle at which the spring is relaxed")


@dataclass(frozen=True)
class StructureParams(FlatParams):
    """The structural mode of one axis: its payload coupled to the motor's rotor (inertia
    motor.<axis>.rotor_inertia) through a torsional spring and damper, a two-inertia model
    (gimbal_plant.kernels.structure, docs/model.md#structural-mode). Given either as the free-free
    resonance ``frequency`` (Hz) with its ``damping_ratio``, or as ``stiffness`` and ``damping``;
    off (all 0) by default: the paper's motor turns its payload rigidly."""

    frequency: float = param(
        0.0, rule="nonnegative", unit="Hz",
        doc="Hz, the free-free resonance f_r = sqrt(k / mu) / 2 pi, mu = J_m J_L / (J_m + J_L); 0 = none",
    )  # fmt: skip
    damping_ratio: float = param(
        0.0, rule="fraction", doc="zeta of the mode in [0, 1), c = 2 zeta mu omega_r (with frequency)"
    )
    stiffness: float = param(0.0, rule="nonnegative", doc="N m / rad, k of the shaft (instead of frequency)")
    damping: float = param(0.0, rule="nonnegative", doc="N m s / rad, c of the shaft (with stiffness)")

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.frequency > 0.0 and (self.stiffness > 0.0 or self.damping > 0.0):
            raise ParameterError(
                "frequency", "give frequency (with damping_ratio) or stiffness (with damping), not both"
            )
        if self.damping_ratio > 0.0 and self.frequency == 0.0:
            raise ParameterError("damping_ratio", "needs a frequency (the mode it damps)")
        if self.damping > 0.0 and self.stiffness == 0.0:
            raise ParameterError("damping", "needs a stiffness (a shaft without a spring is no mode)")

    @property
    def on(self) -> bool:
        return self.frequency > 0.0 or self.stiffness > 0.0

    def shaft(self, rotor: float, payload: float) -> tuple[float, float]:
        """(k, c) of the shaft between a rotor of inertia ``rotor`` and a payload of ``payload``
        (kg m^2): as given, or from the free-free resonance: k = mu omega_r^2, c = 2 zeta mu omega_r."""
        if self.frequency == 0.0:
            return self.stiffness, self.damping
        mu = rotor * payload / (rotor + payload)
        w = 2.0 * math.pi * self.frequency
        return mu * w * w, 2.0 * self.damping_ratio * mu * w


def _default_elevation_limits() -> JointLimitParams:
    # +-2.0 rad: past the largest elevation of the paper's scenarios (1.842 rad, docs/model.md)
    return JointLimitParams(travel=2.0)


@dataclass(frozen=True)
class InitialState(FlatParams):
    """Initial joint state (rad, rad/s); currents and LOS angles start at zero."""

    azimuth: float = param(0.0, rule="angle")
    elevation: float = param(0.0, rule="angle")
    azimuth_rate: float = param(0.0)
    elevation_rate: float = param(0.0)


@dataclass(frozen=True)
class IntegratorParams(FlatParams):
    """Exponential RK4 (ETDRK4) substeps per control step."""

    substeps: int = param(1, rule="count")


def _default_inner() -> GimbalBodyParams:
    # disc M = 1 kg, r = 0.14 m: J_L = 0.0098 about e (Sec. 5); see docs/model.md for r, d and products
    return GimbalBodyParams(InertiaTensor(0.0062, 0.0098, 0.0062, 2.0e-4, 1.0e-4, 0.0))


def _default_outer() -> GimbalBodyParams:
    # B_k chosen so that J_eq(0) = B_k + J_m + A_d = 0.0115 (eq (17)); see docs/model.md
    return GimbalBodyParams(InertiaTensor(0.0040, 0.0030, 0.0036, 1.0e-4, 2.0e-4, 1.5e-4))


@dataclass(frozen=True)
class PlantParams(FlatParams):
    inner: GimbalBodyParams = nested(_default_inner)
    outer: GimbalBodyParams = nested(_default_outer)
    motor_azimuth: MotorParams = nested(MotorParams, flat="motor.azimuth")
    motor_elevation: MotorParams = nested(MotorParams, flat="motor.elevation")
    limits_azimuth: JointLimitParams = nested(JointLimitParams, flat="limits.azimuth")
    limits_elevation: JointLimitParams = nested(_default_elevation_limits, flat="limits.elevation")
    cable_azimuth: CableParams = nested(CableParams, flat="cable.azimuth")
    cable_elevation: CableParams = nested(CableParams, flat="cable.elevation")
    structure_azimuth: StructureParams = nested(StructureParams, flat="structure.azimuth")
    structure_elevation: StructureParams = nested(StructureParams, flat="structure.elevation")
    initial: InitialState = nested(InitialState)
    integrator: IntegratorParams = nested(IntegratorParams)

    def __post_init__(self) -> None:
        super().__post_init__()
        a, b = self.body_inertias()
        el, az = ("" if s.on else " (with motor.{}.rotor_inertia about {})" for s in self.structures())
        check_inertia("inner.inertia" + el.format("elevation", "e"), a)
        check_inertia("outer.inertia" + az.format("azimuth", "k"), b)
        for name, s, m in (
            ("azimuth", self.structure_azimuth, self.motor_azimuth),
            ("elevation", self.structure_elevation, self.motor_elevation),
        ):
            if s.on and not m.rotor_inertia > 0.0:
                raise ParameterError(
                    f"motor.{name}.rotor_inertia", f"must be > 0 with structure.{name} on (the mode's rotor)"
                )
        for name, lim, start in (
            ("azimuth", self.limits_azimuth, self.initial.azimuth),
            ("elevation", self.limits_elevation, self.initial.elevation),
        ):
            if lim.travel > 0.0 and abs(start) > lim.travel:
                raise ParameterError(
                    f"initial.{name}", f"must be within the travel +-{lim.travel} rad (limits.{name}.travel)"
                )

    def structures(self) -> tuple[StructureParams, StructureParams]:
        """The structural modes (elevation, azimuth)."""
        return self.structure_elevation, self.structure_azimuth

    @property
    def flexible(self) -> bool:
        """Whether an axis has its structural mode on (the two-inertia plant)."""
        return self.structure_azimuth.on or self.structure_elevation.on

    def body_inertias(self) -> tuple[np.ndarray, np.ndarray]:
        """The tensors of the bodies the rigid-body dynamics turn: rotor inertia J_m added about e (A)
        and about k (B), except on an axis whose structural mode is on, where the rotor is a body of
        its own (the payload then is inner/outer.inertia alone, docs/model.md#structural-mode)."""
        a = self.inner.inertia.matrix()
        if not self.structure_elevation.on:
            a[1, 1] += self.motor_elevation.rotor_inertia
        b = self.outer.inertia.matrix()
        if not self.structure_azimuth.on:
            b[2, 2] += self.motor_azimuth.rotor_inertia
        return a, b

    def payload_inertia(self, j: int) -> float:
        """J_L of axis j (0 azimuth, 1 elevation), kg m^2, the payload a structural mode's shaft turns:
        A_e (elevation); J_eq of (A.6) at the initial elevation (azimuth: the outer and inner gimbals
        about k; the elevation's rotor spins about e, nothing about k). Of body_inertias."""
        a, b = self.body_inertias()
        if j == 1:
            return float(a[1, 1])
        e0 = self.initial.elevation
        ak = np.array([-math.sin(e0), 0.0, math.cos(e0)])
        return float(b[2, 2] + ak @ a @ ak)

    def shafts(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """(k, c) of the azimuth's and the elevation's shaft ((0, 0) where the mode is off), between the
        rotor (motor.<axis>.rotor_inertia) and the payload (payload_inertia)."""
        return (
            self.structure_azimuth.shaft(self.motor_azimuth.rotor_inertia, self.payload_inertia(0)),
            self.structure_elevation.shaft(self.motor_elevation.rotor_inertia, self.payload_inertia(1)),
        )


def load_plant_params(path: str | Path) -> PlantParams:
    """Read a ROS 2 parameter YAML: ``<node name or /**>: {ros__parameters: {...nested...}}``.

    Parameters outside the plant model (e.g. the node's ``mode``) are not accepted here; a node
    strips its own keys before calling ``PlantParams.from_flat``. An empty file gives the defaults.
    """
    return PlantParams.load(path)
