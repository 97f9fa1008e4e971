"""The gimbal controller: one stabilization loop per served channel, optionally inside a tracking loop.

Channel signals: elevation closes on gyro axis e (w_Ae) and pick-off el; azimuth on gyro axis d
(w_Ad) and pick-off az. In tracking mode the rate commands are ignored and the tracking loop makes
them from the LOS angle commands and the measured LOS angles (lambda_e, lambda_d).
"""

from __future__ import annotations

from collections.abc import Sequence
from types import ModuleType

from gimbal_common.names import CHANNELS
from gimbal_sensors.pickoff import RatePickoff

from gimbal_control import compiled, filters, kernels
from gimbal_control.loops import StabilizationLoop, TrackingLoop
from gimbal_control.params import ControllerParams, LowpassParams, NotchParams

GYRO_AXIS = {"elevation": 1, "azimuth": 2}  # index into the gyro's (r, e, d)
_UNSERVED = (0.0,) * kernels.N_CHANNEL_PARAMS  # an unserved channel's parameters (CH_SERVED = 0)
_IDLE = (0.0,) * kernels.N_CHANNEL_STATE


class GimbalController:
    def __init__(self, params: ControllerParams | None = None, dt: float = 1e-3) -> None:
        self.params = params or ControllerParams()
        self.dt = dt
        p = self.params
        self.loops = {ch: StabilizationLoop(p.structure, p.gains(ch), p, dt, f"{ch}.") for ch in p.served()}
        self.tracking = TrackingLoop(p.tracking.time_constant) if p.mode == "tracking" else None
        self.last_rate_cmd: dict[str, float] = {}
        # What each step hands the kernel, kept between steps: the parameters until one changes
        # (set_gains, set_filters, set_tracking_time_constant), and the state the kernel returned
        # (the loops' state, which load_state keeps, in the kernel's layout) until reset or load_state.
        self._params: tuple[float, ...] | None = None
        self._state: tuple[float, ...] | None = None
        self._step_kernel = None  # control_kernels().controller_step, looked up at the first step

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
        """(v_az, v_el) armature voltages for this step, V; None for a channel not served
        (kernels.controller_step over this controller's kernel_params and kernel_state; compiled
        ahead of time where it is built: gimbal_control.compiled, the same numbers).

        Inputs not used by the configuration (angles in stabilization mode, pick-offs in the
        traditional loop, signals of an unserved channel) may be NaN.
        """
        step = self._step_kernel
        if step is None:
            step = self._step_kernel = control_kernels().controller_step
        code, bad, v_az, v_el, st = step(
            self.kernel_params,
            self._state if self._state is not None else self.kernel_state,
            rate_cmd_el,
            rate_cmd_az,
            angle_cmd_el,
            angle_cmd_az,
            float(gyro_rate_rde[1]),
            float(gyro_rate_rde[2]),
            pickoff_az,
            pickoff_el,
            los_angle_el,
            los_angle_az,
        )  # fmt: skip  (GYRO_AXIS: e, d)
        if code:
            raise ValueError(input_error(code, bad))
        self.load_state(st)
        self._state = st
        loops = self.loops
        return (v_az if "azimuth" in loops else None), (v_el if "elevation" in loops else None)

    @property
    def kernel_params(self) -> tuple[float, ...]:
        """This controller's parameters in the kernels' layout (gimbal_control.kernels.C_*)."""
        if self._params is None:
            el, az = self.loops.get("elevation"), self.loops.get("azimuth")
            t = float(self.tracking.time_constant) if self.tracking is not None else 0.0
            self._params = (
                (t,)
                + (el.kernel_params if el is not None else _UNSERVED)
                + (az.kernel_params if az is not None else _UNSERVED)
            )
        return self._params

    @property
    def kernel_state(self) -> tuple[float, ...]:
        """This controller's state in the kernels' layout (gimbal_control.kernels.CST_*)."""
        el, az = self.loops.get("elevation"), self.loops.get("azimuth")
        return (el.kernel_state if el is not None else _IDLE) + (az.kernel_state if az is not None else _IDLE)

    def load_state(self, st) -> None:
        """Take the state a kernel returned (gimbal_control.kernels.CST_*)."""
        self._state = None
        el, az = self.loops.get("elevation"), self.loops.get("azimuth")
        if el is not None:
            el.load_state(st[kernels.CST_EL : kernels.CST_EL + kernels.N_CHANNEL_STATE])
            self.last_rate_cmd["elevation"] = el.rate_command
        if az is not None:
            az.load_state(st[kernels.CST_AZ : kernels.CST_AZ + kernels.N_CHANNEL_STATE])
            self.last_rate_cmd["azimuth"] = az.rate_command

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
        self._params = None

    def check_filters(self, params: ControllerParams) -> None:
        """A ValueError if ``params``' loop filters cannot run at this controller's rate (a centre
        or cutoff at or above the Nyquist frequency); changes nothing."""
        for ch in self.loops:
            g = params.gains(ch)
            filters.notch_params(g.notch, self.dt, f"{ch}.notch")
            filters.lowpass_params(g.lowpass, self.dt, f"{ch}.lowpass")

    def set_filters(self, channel: str, notch: NotchParams, lowpass: LowpassParams) -> None:
        """Runtime change of a served channel's loop filters (bumpless: their histories are kept)."""
        if channel not in self.loops:
            raise ValueError(f"channel {channel!r} is not served (served: {', '.join(self.loops)})")
        self.loops[channel].set_filters(notch, lowpass, f"{channel}.")
        self._params = None

    def set_tracking_time_constant(self, time_constant: float) -> None:
        """Runtime change of the tracking loop's time constant T (Fig 12), from the next step on."""
        if self.tracking is None:
            raise ValueError("not a tracking controller")
        self.tracking.time_constant = time_constant
        self._params = None

    def reset(self) -> None:
        for loop in self.loops.values():
            loop.reset()
        self.last_rate_cmd.clear()
        self._state = None


_KERNELS: ModuleType | None = None


def control_kernels() -> ModuleType:
    """The module whose controller_step GimbalController calls: the compiled one where it is built
    (gimbal_control.compiled), gimbal_control.kernels otherwise (looked up once a process)."""
    global _KERNELS
    if _KERNELS is None:
        _KERNELS = compiled.kernels() or kernels
    return _KERNELS


def input_error(code: int, value: float) -> str:
    """The message of kernels.controller_step's non-zero status ``code`` for the input's ``value``."""
    channel, which = divmod(code - 1, 3)
    return f"{CHANNELS[channel]}: input {kernels.INPUT_NAMES[which]} is not finite ({value!r})"
