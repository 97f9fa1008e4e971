"""Rate pick-off of the cascade inner loop (Fig 6): the rate of the motor and its load per axis.

Sampled at step k and used at step k (no delay; docs/architecture.md explains why). Source
``inertial``: the gimbal's inertial rate about the motor axis, w_Bk (azimuth, eq 4c) and w_Ae
(elevation, eq 5b) — our reading of the paper, whose motor block outputs the inertial rate.
Source ``relative``: the joint rates eta_dot, eps_dot (tachometer or encoder).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gimbal_sensors.kernels import pickoff_sense
from gimbal_sensors.params import PickoffParams

DEG = math.pi / 180.0


class RatePickoff:
    """Measured (azimuth, elevation) motor-axis rates, rad/s. Deterministic for a given seed."""

    def __init__(self, params: PickoffParams | None = None, seed: int = 0) -> None:
        self.params = params or PickoffParams()
        self.seed = seed
        self._std = self.params.noise_dps * DEG
        self._lsb = self.params.quantization_dps * DEG
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.seed)

    def measure(self, eta_d: float, eps_d: float, omega_B_k: float, omega_A_e: float) -> tuple[float, float]:
        """(az, el) rate for the current step from the plant's joint and inertial rates."""
        if self.params.source == "inertial":
            az, el = omega_B_k, omega_A_e
        else:
            az, el = eta_d, eps_d
        return self._sense(float(az)), self._sense(float(el))

    def measure_outputs(self, outputs: Any) -> tuple[float, float]:
        """Same, from a gimbal_plant PlantOutputs (eta_d, eps_d, omega_B[2], omega_A[1])."""
        return self.measure(outputs.eta_d, outputs.eps_d, outputs.omega_B[2], outputs.omega_A[1])

    def _sense(self, rate: float) -> float:
        noise = float(self._rng.standard_normal()) if self._std > 0.0 else 0.0
        return pickoff_sense(rate, self._std, noise, self._lsb)
