"""Rate pick-off of the cascade inner loop (Fig 6): the rate of the motor and its load per axis.

Sampled at step k and used at step k (no delay by default; docs/architecture.md explains why; a
front end's transport delay per joint is ``delay_samples``, gimbal_common.delay_line). Source
``inertial``: the gimbal's inertial rate about the motor axis, w_Bk (azimuth, eq 4c) and w_Ae
(elevation, eq 5b) — our reading of the paper, whose motor block outputs the inertial rate.
Source ``relative``: the joint rates eta_dot, eps_dot (tachometer or encoder).
"""

from __future__ import annotations

import math

import numpy as np

from gimbal_common import delay_line
from gimbal_sensors import kernels
from gimbal_sensors.gyro import draws_array, sensor_kernels
from gimbal_sensors.params import PickoffParams

DEG = math.pi / 180.0


class RatePickoff:
    """Measured (azimuth, elevation) motor-axis rates, rad/s. Deterministic for a given seed.

    A holder: ``kernel_params`` (gimbal_sensors.kernels.K_*) for the kernel pickoff_measure, which it
    calls with the draws of its seeded generator (compiled where it is built: gyro.sensor_kernels),
    and ``line``: the readings' delay lines (azimuth, elevation; gimbal_common.delay_line), filled
    with the first reading."""

    def __init__(self, params: PickoffParams | None = None, seed: int = 0) -> None:
        self.params = params or PickoffParams()
        self.seed = seed
        p = self.params
        par = [0.0] * kernels.N_PICKOFF_PARAMS
        par[kernels.K_SOURCE] = (
            kernels.PICKOFF_INERTIAL if p.source == "inertial" else kernels.PICKOFF_RELATIVE
        )
        par[kernels.K_STD] = p.noise_dps * DEG
        par[kernels.K_LSB] = p.quantization_dps * DEG
        self.kernel_params = tuple(par)
        self._draw_count = kernels.pickoff_draws(self.kernel_params)
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.seed)
        d = self.params.delay_samples
        self.line = delay_line.new_lines((d.azimuth, d.elevation))
        # new_lines' layout: each line's head is its length, so the heads are 0 exactly without a delay
        self._delayed = self.line[0] != 0.0 or self.line[1] != 0.0
        self.started = False

    def draw_noise(self, count: int) -> list[float]:
        """The next ``count`` standard-normal draws of this pick-off's generator (the kernel's noise)."""
        return self._rng.standard_normal(count).tolist() if count else []

    def measure(self, eta_d: float, eps_d: float, omega_B_k: float, omega_A_e: float) -> tuple[float, float]:
        """(az, el) rate for the current step from the plant's joint and inertial rates."""
        k = sensor_kernels()
        n = self._draw_count
        noise = self.draw_noise(n) if k is kernels else draws_array(self._rng, n)
        az, el, _ = k.pickoff_measure(
            self.kernel_params, float(eta_d), float(eps_d), float(omega_B_k), float(omega_A_e), noise, 0
        )
        if not self.started:  # before the first reading the rate was the first reading's
            self.started = True
            delay_line.fill2(self.line, az, el)
        if not self._delayed:  # delay2 of no delay: the reading itself
            return az, el
        return delay_line.delay2(self.line, az, el)
