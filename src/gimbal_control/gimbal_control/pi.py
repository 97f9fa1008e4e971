"""Discrete PI controller u = Kp e + Ki/s e, with output saturation and anti-windup.

The integral *term* I (in output units) is the state, so set_gains() with a new Ki changes only the
slope of I, never its value: the output does not jump (bumpless). Discretizations of Ki/s:
  tustin:          I_k = I_{k-1} + Ki dt/2 (e_k + e_{k-1})   (trapezoid, zero phase error; default)
  backward_euler:  I_k = I_{k-1} + Ki dt e_k
with e_{-1} = 0 after reset (the z-transform convention). u_k = sat(Kp e_k + I_k). Anti-windup:
  back_calculation: I_k += Kb dt (sat(u) - u), Kb = 1/Tt (Astrom & Hagglund; control_toolbox's
                    "back calculation");
  conditional:      I_k keeps I_{k-1} when u saturates and the increment would push it further out
                    (conditional integration / clamping);
  none:             the integral winds up.
"""

from __future__ import annotations

import math

from gimbal_control import kernels
from gimbal_control.kernels import ANTI_WINDUP_CODES, pi_step

DISCRETIZATIONS = ("tustin", "backward_euler")
ANTI_WINDUP = ("back_calculation", "conditional", "none")


class PIController:
    def __init__(
        self,
        kp: float,
        ki: float,
        dt: float,
        *,
        limit: float = math.inf,
        discretization: str = "tustin",
        anti_windup: str = "back_calculation",
        back_calculation_gain: float = 100.0,
    ) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt: must be a finite period > 0, got {dt!r}")
        if discretization not in DISCRETIZATIONS:
            raise ValueError(f"discretization: must be one of {', '.join(DISCRETIZATIONS)}")
        if anti_windup not in ANTI_WINDUP:
            raise ValueError(f"anti_windup: must be one of {', '.join(ANTI_WINDUP)}")
        if not limit > 0:
            raise ValueError(f"limit: must be > 0, got {limit!r}")
        if not (math.isfinite(back_calculation_gain) and back_calculation_gain > 0):
            raise ValueError(f"back_calculation_gain: must be finite and > 0, got {back_calculation_gain!r}")
        self.dt = dt
        self.limit = limit
        self.discretization = discretization
        self.anti_windup = anti_windup
        self.kb = back_calculation_gain
        self._tustin = discretization == "tustin"
        self._aw_code = ANTI_WINDUP_CODES[anti_windup]
        self.set_gains(kp, ki)
        self.reset()

    def set_gains(self, kp: float, ki: float) -> None:
        """New gains from the next step on; the integral term is kept (bumpless in Ki)."""
        for name, v in (("kp", kp), ("ki", ki)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: must be finite and >= 0, got {v!r}")
        self.kp = float(kp)
        self.ki = float(ki)
        self.kernel_params = self._pack()  # the kernels' layout (gimbal_control.kernels.PI_*)

    def reset(self, integral: float = 0.0) -> None:
        self.integral = float(integral)
        self.e_prev = 0.0  # the error of the last step (the Tustin trapezoid's other end)
        self.saturated = False

    def _pack(self) -> tuple[float, ...]:
        par = [0.0] * kernels.N_PI_PARAMS
        par[kernels.PI_KP], par[kernels.PI_KI], par[kernels.PI_DT] = self.kp, self.ki, self.dt
        par[kernels.PI_LIMIT], par[kernels.PI_KB] = self.limit, self.kb
        par[kernels.PI_TUSTIN] = 1.0 if self._tustin else 0.0
        par[kernels.PI_ANTI_WINDUP] = float(self._aw_code)
        return tuple(float(v) for v in par)

    def step(self, error: float) -> float:
        """Output for the error sampled at this step (direct feedthrough through Kp)."""
        e = float(error)
        if not math.isfinite(e):
            raise ValueError(f"PI error input must be finite, got {e!r}")
        u, self.integral, self.saturated = pi_step(
            self.kp, self.ki, self.dt, self.limit, self._tustin, self._aw_code, self.kb,
            self.integral, self.e_prev, e,
        )  # fmt: skip
        self.e_prev = e
        return u
