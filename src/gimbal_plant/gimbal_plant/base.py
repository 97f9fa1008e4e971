"""Base (platform P) motion as seen by the plant: one sample per control step; base-motion and
command profiles (functions of time, built from ``gimbal_plant.profiles`` signals).

Frame P is the paper's (i, j, k) body frame, k down (FRD). Within a step the plant uses
omega(t) = omega_k + omega_dot_k (t - t_k) and holds omega_dot_k and linear_accel.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from gimbal_plant.profiles import Constant, Signal, signal_from_spec

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class BaseSample:
    """Base inertial angular rate (rad/s), its derivative (rad/s^2), linear acceleration (m/s^2), frame P."""

    omega: Vec3 = (0.0, 0.0, 0.0)
    omega_dot: Vec3 = (0.0, 0.0, 0.0)
    linear_accel: Vec3 = (0.0, 0.0, 0.0)

    @classmethod
    def still(cls) -> BaseSample:
        """A base at rest: no rotation, no acceleration."""
        return cls()


class BaseMotion:
    """Base motion as functions of time: ω_p about (i, j, k) and linear acceleration along (i, j, k).

    ``sample(t)`` gives ω_p(t), its exact derivative (steps contribute 0: see ``gimbal_plant.profiles``)
    and the linear acceleration, all in frame P and SI units.
    """

    __slots__ = ("omega_profiles", "linear_accel_profiles")

    def __init__(
        self,
        omega_profiles: Sequence[Signal | None] = (None, None, None),
        linear_accel_profiles: Sequence[Signal | None] = (None, None, None),
    ) -> None:
        if len(omega_profiles) != 3 or len(linear_accel_profiles) != 3:
            raise ValueError("BaseMotion needs three angular-rate and three acceleration profiles (i, j, k)")
        zero = Constant(0.0)
        self.omega_profiles: tuple[Signal, ...] = tuple(p or zero for p in omega_profiles)
        self.linear_accel_profiles: tuple[Signal, ...] = tuple(p or zero for p in linear_accel_profiles)

    @classmethod
    def still(cls) -> BaseMotion:
        return cls()

    def sample(self, t: float) -> BaseSample:
        wi, wdi = self.omega_profiles[0].both(t)
        wj, wdj = self.omega_profiles[1].both(t)
        wk, wdk = self.omega_profiles[2].both(t)
        a = self.linear_accel_profiles
        return BaseSample((wi, wj, wk), (wdi, wdj, wdk), (a[0].value(t), a[1].value(t), a[2].value(t)))

    def to_spec(self) -> dict[str, Any]:
        return {
            "omega": [p.to_spec() for p in self.omega_profiles],
            "linear_accel": [p.to_spec() for p in self.linear_accel_profiles],
        }

    @classmethod
    def from_spec(cls, spec: dict[str, Any]) -> BaseMotion:
        return cls(
            [signal_from_spec(s) for s in spec["omega"]], [signal_from_spec(s) for s in spec["linear_accel"]]
        )


CommandSample = tuple[float, float, float, float]


@dataclass(eq=False, slots=True)
class CommandProfile:
    """LOS commands as functions of time (SI): rates (rad/s) and angles (rad) per channel.

    ``sample(t) -> (rate_el, rate_az, angle_el, angle_az)``; an absent signal samples as NaN.
    """

    rate_el: Signal | None = None
    rate_az: Signal | None = None
    angle_el: Signal | None = None
    angle_az: Signal | None = None

    @classmethod
    def zero(cls) -> CommandProfile:
        """Zero LOS-rate command on both channels (hold the line of sight still in inertial space)."""
        return cls(Constant(0.0), Constant(0.0))

    @property
    def has_angles(self) -> bool:
        return self.angle_el is not None or self.angle_az is not None

    def sample(self, t: float) -> CommandSample:
        nan = math.nan
        return (
            nan if self.rate_el is None else self.rate_el.value(t),
            nan if self.rate_az is None else self.rate_az.value(t),
            nan if self.angle_el is None else self.angle_el.value(t),
            nan if self.angle_az is None else self.angle_az.value(t),
        )

    def to_spec(self) -> dict[str, Any]:
        return {
            name: (None if sig is None else sig.to_spec())
            for name, sig in zip(
                self.__slots__, (self.rate_el, self.rate_az, self.angle_el, self.angle_az), strict=True
            )
        }

    @classmethod
    def from_spec(cls, spec: dict[str, Any]) -> CommandProfile:
        return cls(**{name: signal_from_spec(spec.get(name)) for name in cls.__slots__})


class DisturbanceTorque:
    """External disturbance torques on the joints as functions of time (N m): azimuth about k,
    elevation about e, added to each joint's net torque (docs/scenarios.md#disturbance-torque).
    The plant samples them at each step's time and holds them over the step (as the voltages).
    ``sample(t) -> (azimuth, elevation)``; an absent signal is 0."""

    __slots__ = ("azimuth", "elevation")

    def __init__(self, azimuth: Signal | None = None, elevation: Signal | None = None) -> None:
        self.azimuth = azimuth
        self.elevation = elevation

    @property
    def is_zero(self) -> bool:
        """No torque on either joint (so a run computes the very floats it did without one)."""
        return self.azimuth is None and self.elevation is None

    def sample(self, t: float) -> tuple[float, float]:
        az = 0.0 if self.azimuth is None else self.azimuth.value(t)
        el = 0.0 if self.elevation is None else self.elevation.value(t)
        return az, el

    def to_spec(self) -> dict[str, Any]:
        """JSON-able, SI; {} when there is none."""
        out = {}
        for name in self.__slots__:
            sig = getattr(self, name)
            if sig is not None:
                out[name] = sig.to_spec()
        return out

    @classmethod
    def from_spec(cls, spec: dict[str, Any] | None) -> DisturbanceTorque:
        spec = spec or {}
        unknown = set(spec) - set(cls.__slots__)
        if unknown:
            raise ValueError(
                f"disturbance torque: unknown joint(s) {sorted(unknown)}; expected azimuth, elevation"
            )
        return cls(**{name: signal_from_spec(spec.get(name)) for name in cls.__slots__})
