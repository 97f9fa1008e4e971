"""The gimbal controller: one stabilization loop per served channel, optionally inside a tracking loop.

Channel signals: elevation closes on gyro axis e (w_Ae) and pick-off el; azimuth on gyro axis d
(w_Ad) and pick-off az. In tracking mode the rate commands are ignored and the tracking loop makes
them from the LOS angle commands and the measured LOS angles (lambda_e, lambda_d).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from math import isfinite

from gimbal_sensors.pickoff import RatePickoff

from gimbal_control.loops import StabilizationLoop, TrackingLoop
from gimbal_control.params import ControllerParams

GYRO_AXIS = {"elevation": 1, "azimuth": 2}  # index into the gyro's (r, e, d)


class GimbalController:
    def __init__(self, params: ControllerParams | None = None, dt: float = 1e-3) -> None:
        self.params = params or ControllerParams()
        self.dt = dt
        p = self.params
        self.loops = {ch: StabilizationLoop(p.structure, p.gains(ch), p, dt) for ch in p.served()}
        self.tracking = TrackingLoop(p.tracking.time_constant) if p.mode == "tracking" else None
        self.last_rate_cmd: dict[str, float] = {}

    def make_pickoff(self, seed: int = 0) -> RatePickoff:
        """The inner-loop rate sensor these params select (inner_feedback, noise, quantization)."""
        return RatePickoff(self.params.pickoff_params(), seed=seed)

    def step(
        self,
        rate_cmd_el: float,
        rate_cmd_az: float,
        angle_cmd_el: float,
        angle_cmd_az: float,
        gyro_rate_rde: Sequence[float],
        pickoff_az: float,
        pickoff_el: float,
        los_angle_el: float,
        los_angle_az: float,
    ) -> tuple[float | None, float | None]:
        """(v_az, v_el) armature voltages for this step, V; None for a channel not served.

        Inputs not used by the configuration (angles in stabilization mode, pick-offs in the
        traditional loop, signals of an unserved channel) may be NaN.
        """
        out_el: float | None = None
        out_az: float | None = None
        tracking = self.tracking
        for ch, loop in self.loops.items():
            el = ch == "elevation"
            if tracking is not None:
                cmd = tracking.rate_command(
                    *((angle_cmd_el, los_angle_el) if el else (angle_cmd_az, los_angle_az))
                )
            else:
                cmd = rate_cmd_el if el else rate_cmd_az
            gyro = float(gyro_rate_rde[1 if el else 2])  # GYRO_AXIS
            po = (pickoff_el if el else pickoff_az) if loop.inner is not None else None
            if not (isfinite(cmd) and isfinite(gyro) and (po is None or isfinite(po))):
                _require_finite(ch, cmd=cmd, gyro=gyro, pickoff=0.0 if po is None else po)
            self.last_rate_cmd[ch] = cmd
            u = loop.step(cmd, gyro, po)
            if el:
                out_el = u
            else:
                out_az = u
        return out_az, out_el

    def set_gains(
        self,
        channel: str,
        outer: tuple[float, float] | None = None,
        inner: tuple[float, float] | None = None,
    ) -> None:
        """Runtime (kp, ki) change of a served channel's outer and/or inner PI (bumpless)."""
        if channel not in self.loops:
            raise ValueError(f"channel {channel!r} is not served (served: {', '.join(self.loops)})")
        self.loops[channel].set_gains(outer=outer, inner=inner)

    def reset(self) -> None:
        for loop in self.loops.values():
            loop.reset()
        self.last_rate_cmd.clear()


def _require_finite(channel: str, **values: float) -> None:
    for name, v in values.items():
        if not math.isfinite(v):
            raise ValueError(f"{channel}: input {name} is not finite ({v!r})")
