"""One channel's stabilization loop (traditional Fig 2 or cascade Fig 6) and the tracking loop (Fig 12).

traditional: v = sat_V(K(s) (w_cmd - w_gyro))                       K: eq (16), V per rad/s
cascade:     w_ref = sat_W(K(s) (w_cmd - w_gyro))                   K: eq (16), (rad/s)/(rad/s)
             v = sat_V(G_PI(s) (w_ref - w_pickoff))                 G_PI: eq (19), V per rad/s
tracking:    w_cmd = (lambda_cmd - lambda_meas) / T                 unity angle receiver, T = 0.08 s
"""

from __future__ import annotations

import math

from gimbal_control import kernels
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
        self.rate_command = math.nan  # last rate command, rad/s

    def step(self, rate_cmd: float, gyro_rate: float, pickoff_rate: float | None = None) -> float:
        """The armature voltage for this step (kernels.channel_step)."""
        if self.inner is not None and pickoff_rate is None:
            raise ValueError("cascade loop needs the pick-off rate")
        cmd, gyro = float(rate_cmd), float(gyro_rate)
        pick = math.nan if pickoff_rate is None else float(pickoff_rate)
        if not math.isfinite(cmd - gyro) or (self.inner is not None and not math.isfinite(pick)):
            raise ValueError(f"loop inputs must be finite, got cmd {cmd!r}, gyro {gyro!r}, pickoff {pick!r}")
        u, st = kernels.channel_step(self.kernel_params, 0, self.kernel_state, 0, cmd, gyro, pick)
        self.load_state(st)
        return u

    @property
    def kernel_params(self) -> tuple[float, ...]:
        """This channel's parameters in the kernels' layout (gimbal_control.kernels.CH_*)."""
        inner = self.inner if self.inner is not None else self.outer  # unused by the traditional loop
        return (1.0, 0.0 if self.inner is None else 1.0, *self.outer.kernel_params, *inner.kernel_params)

    @property
    def kernel_state(self) -> tuple[float, ...]:
        """This channel's state in the kernels' layout (gimbal_control.kernels.CS_*)."""
        o, i = self.outer, self.inner
        st = [0.0] * kernels.N_CHANNEL_STATE
        st[kernels.CS_I_OUTER], st[kernels.CS_E_OUTER] = o.integral, o.e_prev
        st[kernels.CS_SAT_OUTER] = 1.0 if o.saturated else 0.0
        if i is not None:
            st[kernels.CS_I_INNER], st[kernels.CS_E_INNER] = i.integral, i.e_prev
            st[kernels.CS_SAT_INNER] = 1.0 if i.saturated else 0.0
        st[kernels.CS_RATE_REF] = self.rate_reference
        st[kernels.CS_RATE_CMD] = self.rate_command
        return tuple(st)

    def load_state(self, st) -> None:
        """Take the state a kernel returned (gimbal_control.kernels.CS_*)."""
        o, i = self.outer, self.inner
        o.integral, o.e_prev = st[kernels.CS_I_OUTER], st[kernels.CS_E_OUTER]
        o.saturated = st[kernels.CS_SAT_OUTER] != 0.0
        if i is not None:
            i.integral, i.e_prev = st[kernels.CS_I_INNER], st[kernels.CS_E_INNER]
            i.saturated = st[kernels.CS_SAT_INNER] != 0.0
        self.rate_reference = st[kernels.CS_RATE_REF]
        self.rate_command = st[kernels.CS_RATE_CMD]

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
        self.rate_command = math.nan


class TrackingLoop:
    """Fig 12: rate command = (lambda_cmd - lambda_measured) / T (unity angle receiver)."""

    def __init__(self, time_constant: float) -> None:
        if not (math.isfinite(time_constant) and time_constant > 0):
            raise ValueError(f"time_constant: must be finite and > 0, got {time_constant!r}")
        self.time_constant = time_constant

    def rate_command(self, angle_cmd: float, angle_measured: float) -> float:
        return tracking_rate_command(angle_cmd, angle_measured, self.time_constant)
