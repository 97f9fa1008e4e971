"""One channel's stabilization loop (traditional Fig 2 or cascade Fig 6) and the tracking loop (Fig 12).

traditional: v = sat_V(K(s) (w_cmd - w_gyro))                       K: eq (16), V per rad/s
cascade:     w_ref = sat_W(K(s) (w_cmd - w_gyro))                   K: eq (16), (rad/s)/(rad/s)
             v = sat_V(G_PI(s) (w_ref - w_pickoff))                 G_PI: eq (19), V per rad/s
tracking:    w_cmd = (lambda_cmd - lambda_meas) / T                 unity angle receiver, T = 0.08 s
"""

from __future__ import annotations

import math

from gimbal_control.kernels import tracking_rate_command
from gimbal_control.params import AzimuthGains, ControllerParams, ElevationGains
from gimbal_control.pi import PIController


class StabilizationLoop:
    """Rate loop of one channel; step() returns the armature voltage (V)."""

    def __init__(
        self, structure: str, gains: ElevationGains | AzimuthGains, params: ControllerParams, dt: float
    ) -> None:
        if structure not in ("cascade", "traditional"):
            raise ValueError(f"structure: must be cascade or traditional, got {structure!r}")
        self.structure = structure
        common = {
            "discretization": params.discretization,
            "anti_windup": params.anti_windup,
            "back_calculation_gain": params.back_calculation_gain,
        }
        outer_limit = params.voltage_limit if structure == "traditional" else params.rate_reference_limit
        self.outer = PIController(gains.outer.kp, gains.outer.ki, dt, limit=outer_limit, **common)
        self.inner: PIController | None = None
        if structure == "cascade":
            self.inner = PIController(
                gains.inner.kp, gains.inner.ki, dt, limit=params.voltage_limit, **common
            )
        self.rate_reference = math.nan  # last cascade inner-loop reference, rad/s (NaN: traditional)

    def step(self, rate_cmd: float, gyro_rate: float, pickoff_rate: float | None = None) -> float:
        u = self.outer.step(rate_cmd - gyro_rate)
        if self.inner is None:
            return u
        if pickoff_rate is None:
            raise ValueError("cascade loop needs the pick-off rate")
        self.rate_reference = u
        return self.inner.step(u - pickoff_rate)

    def set_gains(
        self, outer: tuple[float, float] | None = None, inner: tuple[float, float] | None = None
    ) -> None:
        """(kp, ki) of the outer and/or inner PI; integral terms are kept (bumpless)."""
        if outer is not None:
            self.outer.set_gains(*outer)
        if inner is not None:
            if self.inner is None:
                raise ValueError("the traditional loop has no inner PI")
            self.inner.set_gains(*inner)

    def reset(self) -> None:
        self.outer.reset()
        if self.inner is not None:
            self.inner.reset()
        self.rate_reference = math.nan


class TrackingLoop:
    """Fig 12: rate command = (lambda_cmd - lambda_measured) / T (unity angle receiver)."""

    def __init__(self, time_constant: float) -> None:
        if not (math.isfinite(time_constant) and time_constant > 0):
            raise ValueError(f"time_constant: must be finite and > 0, got {time_constant!r}")
        self.time_constant = time_constant

    def rate_command(self, angle_cmd: float, angle_measured: float) -> float:
        return tracking_rate_command(angle_cmd, angle_measured, self.time_constant)
