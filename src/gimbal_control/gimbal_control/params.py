"""Controller parameters: the traditional (Fig 2) and cascade (Fig 6) loops and the tracking loop (Fig 12).

SI inside: rates rad/s, voltages V. The paper's PI gains read as V per rad/s (traditional, and the
cascade's inner PI) and (rad/s) per (rad/s) (the cascade's outer PI). config/controller.yaml holds
exactly these defaults; docs/control.md explains each.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from gimbal_common.names import BOTH, LOOPS
from gimbal_common.params import FlatParams, ParameterError, nested, param, read_ros_params
from gimbal_sensors.params import JointDelays, PickoffParams

from gimbal_common import names
from gimbal_control.pi import ANTI_WINDUP, DISCRETIZATIONS

__all__ = [
    "ChannelGains",
    "LowpassParams",
    "NotchParams",
    "ControllerParams",
    "ElevationGains",
    "AzimuthGains",
    "PIGains",
    "ParameterError",
    "TrackingParams",
    "load_controller_params",
]

STRUCTURES = LOOPS
MODES = ("stabilization", "tracking")
CHANNELS = (BOTH, *names.CHANNELS)  # which channels a controller serves
FEEDBACKS = ("inertial", "relative")


@dataclass(frozen=True)
class PIGains(FlatParams):
    kp: float = param(0.0, rule="nonnegative")
    ki: float = param(0.0, rule="nonnegative")


@dataclass(frozen=True)
class NotchParams(FlatParams):
    """Notch on the channel's voltage command (gimbal_control.filters; off by default)."""

    enabled: bool = param(False)
    frequency_hz: float = param(100.0, rule="positive", doc="Hz, centre (below the Nyquist frequency)")
    width_hz: float = param(20.0, rule="positive", doc="Hz, -3 dB width of the infinitely deep notch")
    depth_db: float = param(20.0, rule="positive", doc="dB, attenuation at the centre")


@dataclass(frozen=True)
class LowpassParams(FlatParams):
    """Low-pass on the channel's voltage command, after the notch (gimbal_control.filters; off)."""

    enabled: bool = param(False)
    order: int = param(2, rule="count", doc="1 or 2")
    cutoff_hz: float = param(200.0, rule="positive", doc="Hz, -3 dB (1st order) / natural (2nd)")
    damping_ratio: float = param(0.7071067811865476, rule="positive", doc="2nd order only")

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.order not in (1, 2):
            raise ParameterError("order", f"must be 1 or 2, got {self.order!r}")


def _outer(kp: float) -> PIGains:
    return PIGains(kp=kp, ki=12.5)


@dataclass(frozen=True)
class ElevationGains(FlatParams):
    # eq (16): K_EL = 0.09 + 12.5/s; eq (19): G_PI = 40 + 5/s (inner, cascade only)
    outer: PIGains = nested(lambda: _outer(0.09))
    inner: PIGains = nested(lambda: PIGains(kp=40.0, ki=5.0))
    notch: NotchParams = nested(NotchParams)
    lowpass: LowpassParams = nested(LowpassParams)


@dataclass(frozen=True)
class AzimuthGains(FlatParams):
    # eq (16): K_AZ = 0.5 + 12.5/s; eq (19): G_PI = 40 + 5/s (inner, cascade only)
    outer: PIGains = nested(lambda: _outer(0.5))
    inner: PIGains = nested(lambda: PIGains(kp=40.0, ki=5.0))
    notch: NotchParams = nested(NotchParams)
    lowpass: LowpassParams = nested(LowpassParams)


ChannelGains = ElevationGains | AzimuthGains


@dataclass(frozen=True)
class TrackingParams(FlatParams):
    time_constant: float = param(0.08, rule="positive", doc="s; Fig 12: tracking gain 1/T, T = 0.08 s")


@dataclass(frozen=True)
class ControllerParams(FlatParams):
    structure: str = param("cascade", choices=STRUCTURES)
    mode: str = param("stabilization", choices=MODES)
    channels: str = param(BOTH, choices=CHANNELS)
    inner_feedback: str = param("inertial", choices=FEEDBACKS, doc="pick-off source of the inner loop")
    pickoff_noise_dps: float = param(0.0, rule="nonnegative", doc="deg/s per sample; 0 = ideal")
    pickoff_quantization_dps: float = param(0.0, rule="nonnegative", doc="deg/s LSB; 0 = off")
    # the pick-off front end's transport delay per joint, samples (docs/model.md#transport-delays)
    pickoff_delay_samples: JointDelays = nested(JointDelays)
    discretization: str = param("tustin", choices=DISCRETIZATIONS)
    anti_windup: str = param("back_calculation", choices=ANTI_WINDUP)
    back_calculation_gain: float = param(100.0, rule="positive", doc="1/s, tracking gain Kb = 1/Tt")
    voltage_limit: float = param(27.0, rule="positive", doc="V; Table 1 nominal voltage")
    rate_reference_limit: float = param(31.7, rule="positive", doc="rad/s; Table 1 no-load 303 rpm")
    elevation: ElevationGains = nested(ElevationGains)
    azimuth: AzimuthGains = nested(AzimuthGains)
    tracking: TrackingParams = nested(TrackingParams)

    def gains(self, channel: str) -> ElevationGains | AzimuthGains:
        if channel not in names.CHANNELS:
            raise ParameterError("channel", f"must be one of {', '.join(names.CHANNELS)}; got {channel!r}")
        return self.elevation if channel == "elevation" else self.azimuth

    def served(self) -> tuple[str, ...]:
        """The channels this controller drives, in (elevation, azimuth) order."""
        return names.CHANNELS if self.channels == BOTH else (self.channels,)

    def pickoff_params(self) -> PickoffParams:
        """The inner loop's rate pick-off (gimbal_sensors.pickoff.RatePickoff) these params select."""
        return PickoffParams(
            source=self.inner_feedback,
            noise_dps=self.pickoff_noise_dps,
            quantization_dps=self.pickoff_quantization_dps,
            delay_samples=self.pickoff_delay_samples,
        )


# Core names the controller node declares under another ROS name: its own ``mode`` parameter is
# realtime/lockstep (DESIGN.md), so the stabilization/tracking choice is ``loop_mode`` there and in
# config/controller.yaml, which serves both the node (--params-file) and this loader.
ROS_NAMES = {"mode": "loop_mode"}


def load_controller_params(path: str | Path) -> ControllerParams:
    """ControllerParams from a ROS 2 parameter YAML (e.g. config/controller.yaml; ROS names)."""
    flat = read_ros_params(path)
    for core, ros in ROS_NAMES.items():
        if ros in flat:
            if core in flat:
                raise ParameterError(ros, f"give either {ros} or {core}, not both", str(path))
            flat[core] = flat.pop(ros)
    return ControllerParams.from_flat(flat, source=str(path))
