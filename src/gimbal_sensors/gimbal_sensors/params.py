"""Sensor parameters: the rate gyro (eq 18, Table 2) and the cascade inner loop's rate pick-off.

Units are SI except where the name says otherwise (``_dps`` = deg/s, data-sheet units).
Defaults and their sources are documented in docs/sensors.md; config/gyro.yaml and
config/pickoff.yaml hold exactly these defaults.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from gimbal_common.params import FlatParams, ParameterError, nested, param

__all__ = [
    "AxisDelays",
    "BiasInstabilityParams",
    "GyroParams",
    "JointDelays",
    "ParameterError",
    "PickoffParams",
    "load_gyro_params",
]


@dataclass(frozen=True)
class BiasInstabilityParams(FlatParams):
    """Slowly wandering bias, per axis, independent axes."""

    # none: constant bias only; gauss_markov: first-order Markov b' = -b/tau + w with stationary
    # std sigma; random_walk: b' = w with std(b(t)) = sigma * sqrt(t / tau).
    model: str = param("none", choices=("none", "gauss_markov", "random_walk"))
    sigma_dps: float = param(0.0, rule="nonnegative", doc="deg/s")
    correlation_time: float = param(100.0, rule="positive", doc="s")


@dataclass(frozen=True)
class AxisDelays(FlatParams):
    """The gyro output's transport delay per axis (r, e, d), in samples of its rate
    (gimbal_common.delay_line; docs/model.md#transport-delays)."""

    r: int = param(0, rule="nonnegative", doc="samples")
    e: int = param(0, rule="nonnegative", doc="samples")
    d: int = param(0, rule="nonnegative", doc="samples")


@dataclass(frozen=True)
class JointDelays(FlatParams):
    """A transport delay per joint (azimuth, elevation), in samples of the control period."""

    azimuth: int = param(0, rule="nonnegative", doc="samples")
    elevation: int = param(0, rule="nonnegative", doc="samples")


@dataclass(frozen=True)
class GyroParams(FlatParams):
    """475T rate gyro (Table 2) modelled per axis by eq (18)."""

    natural_frequency: float = param(50.0, rule="positive", doc="rad/s; eq (18): wn^2 = 2500")
    damping_ratio: float = param(0.7, rule="positive", doc="eq (18): 2 zeta wn = 70")
    initial_state: str = param("rest", choices=("rest", "steady"))
    input_range_dps: float = param(1000.0, rule="positive", doc="deg/s; Table 2: +-40..+-1000")
    saturate: bool = param(True, doc="clip the measurement to +-input_range_dps")
    scale_factor_error: tuple[float, ...] = param((0.0, 0.0, 0.0), length=3, doc="fraction, r e d")
    bias_dps: tuple[float, ...] = param((0.0, 0.0, 0.0), length=3, doc="deg/s, r e d")
    arw_deg_per_sqrt_h: float = param(0.0, rule="nonnegative", doc="angle random walk, deg/sqrt(h)")
    quantization_dps: float = param(0.0, rule="nonnegative", doc="LSB, deg/s; 0 = off")
    bias_instability: BiasInstabilityParams = nested(BiasInstabilityParams)
    delay_samples: AxisDelays = nested(AxisDelays)  # the sensor electronics' output delay

    def __post_init__(self) -> None:
        super().__post_init__()
        if any(abs(s) >= 1.0 for s in self.scale_factor_error):
            raise ParameterError("scale_factor_error", "each element must be in (-1, 1)")


@dataclass(frozen=True)
class PickoffParams(FlatParams):
    """Rate sensor of the cascade inner loop (motor/load rate); no delay unless ``delay_samples``."""

    # inertial: the gimbal's inertial rate about the motor axis (w_Bk azimuth, w_Ae elevation);
    # relative: the joint rate (eta_dot, eps_dot) from a tachometer or encoder.
    source: str = param("inertial", choices=("inertial", "relative"))
    noise_dps: float = param(0.0, rule="nonnegative", doc="white noise std per sample, deg/s")
    quantization_dps: float = param(0.0, rule="nonnegative", doc="LSB, deg/s; 0 = off")
    delay_samples: JointDelays = nested(JointDelays)  # the drive front end's delay of the reading


def load_gyro_params(path: str | Path) -> GyroParams:
    """GyroParams from a ROS 2 parameter YAML (e.g. config/gyro.yaml)."""
    return GyroParams.load(path)
