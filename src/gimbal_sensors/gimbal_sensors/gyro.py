"""Rate gyro on the inner gimbal: eq (18) per axis (r, e, d), discretized exactly (ZOH).

Per axis x = [y, y'], x' = A x + B u with A = [[0, 1], [-wn^2, -2 zeta wn]], B = [0, wn^2],
y = C x, C = [1, 0]. With the true rate u held over a sample (ZOH), x_{k+1} = Phi x_k + Gam u_k,
Phi = expm(A dt), Gam = int_0^dt expm(A s) ds B (one augmented matrix exponential). y_{k+1} = C x_{k+1}
depends on inputs up to k only (strictly proper), so the measurement of step k+1 is ready when
step k's true rate is. Measurement = quantize(sat((1 + sf) y + bias + bias_instability + arw)).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.linalg import expm

from gimbal_sensors import kernels
from gimbal_sensors.params import GyroParams

DEG = math.pi / 180.0


def zoh_matrices(wn: float, zeta: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi 2x2, Gam 2,) of eq (18)'s state-space form for sample period dt (exact ZOH)."""
    a = np.array([[0.0, 1.0], [-(wn**2), -2.0 * zeta * wn]])
    b = np.array([0.0, wn**2])
    m = np.zeros((3, 3))
    m[:2, :2] = a
    m[:2, 2] = b
    e = expm(m * dt)
    return e[:2, :2], e[:2, 2]


class RateGyro:
    """Three-axis rate gyro (r, e, d), rad/s in and out. Deterministic for a given seed."""

    def __init__(self, params: GyroParams | None = None, dt: float = 1e-3, seed: int = 0) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt: must be a finite period > 0, got {dt!r}")
        self.params = params or GyroParams()
        self.dt = dt
        self.seed = seed
        p = self.params
        self._phi, self._gam = zoh_matrices(p.natural_frequency, p.damping_ratio, dt)
        self._scale = 1.0 + np.asarray(p.scale_factor_error)
        self._bias = np.asarray(p.bias_dps) * DEG
        # ARW N deg/sqrt(h) -> N * pi/180 / 60 rad/sqrt(s); white rate noise std per sample N/sqrt(dt).
        self._arw_std = p.arw_deg_per_sqrt_h * DEG / 60.0 / math.sqrt(dt)
        bi = p.bias_instability
        self._bi_sigma = bi.sigma_dps * DEG
        if bi.model == "gauss_markov":
            self._bi_phi = math.exp(-dt / bi.correlation_time)
            self._bi_std = self._bi_sigma * math.sqrt(1.0 - self._bi_phi**2)
        elif bi.model == "random_walk":
            self._bi_phi = 1.0
            self._bi_std = self._bi_sigma * math.sqrt(dt / bi.correlation_time)
        else:
            self._bi_phi, self._bi_std = 1.0, 0.0
        self._limit = p.input_range_dps * DEG if p.saturate else math.inf
        self._lsb = p.quantization_dps * DEG
        # Scalar copies for the per-sample path (plain floats beat numpy on 3 x 2 states by ~10x).
        (p00, p01), (p10, p11) = self._phi.tolist()
        self._coef = (p00, p01, p10, p11, *self._gam.tolist())
        self._scale3 = tuple(self._scale.tolist())
        self._bias3 = tuple(self._bias.tolist())
        self.reset()

    def reset(self) -> None:
        """Back to the state before initial_output(); the noise sequence restarts from the seed."""
        self._rng = np.random.default_rng(self.seed)
        self._xs: tuple[float, ...] = (0.0,) * 6  # (y, y') of r, e, d
        self._bis = (0.0, 0.0, 0.0)

    @property
    def filter_state(self) -> np.ndarray:
        """Copy of the (3, 2) state [y, y'] per axis (r, e, d)."""
        return np.array(self._xs).reshape(3, 2)

    def initial_output(self, true_rate3: Sequence[float]) -> tuple[float, float, float]:
        """y_0 for the true rate at step 0: filter at rest, or at the steady state of that rate."""
        ur, ue, ud = _vec3(true_rate3)
        if self.params.initial_state == "steady":
            self._xs = (ur, 0.0, ue, 0.0, ud, 0.0)  # eq (18) has unit DC gain
        if self._bi_std > 0.0 and self.params.bias_instability.model == "gauss_markov":
            s = self._bi_sigma
            br, be, bd = self._rng.standard_normal(3).tolist()  # start in the stationary law
            self._bis = (s * br, s * be, s * bd)
        return self._measure()

    def step(self, true_rate3: Sequence[float]) -> tuple[float, float, float]:
        """Advance one sample with true_rate3 (step k) held; return the measurement y_{k+1}."""
        ur, ue, ud = _vec3(true_rate3)
        self._xs = kernels.gyro_filter_step(*self._xs, *self._coef, ur, ue, ud)
        if self._bi_std > 0.0:
            noise = self._rng.standard_normal(3).tolist()
            self._bis = kernels.bias_instability_step(self._bi_phi, self._bi_std, *self._bis, *noise)
        return self._measure()

    def _measure(self) -> tuple[float, float, float]:
        xs = self._xs
        noise = self._rng.standard_normal(3).tolist() if self._arw_std > 0.0 else (0.0, 0.0, 0.0)
        return kernels.gyro_measure(
            xs[0], xs[2], xs[4], *self._scale3, *self._bias3, *self._bis, self._arw_std, *noise,
            self._limit, self._lsb,
        )  # fmt: skip


def _vec3(v: Sequence[float]) -> tuple[float, float, float]:
    if isinstance(v, tuple) and len(v) == 3:
        a, b, c = v
        return float(a), float(b), float(c)
    a = np.asarray(v, dtype=float)
    if a.shape != (3,):
        raise ValueError(f"true rate must have 3 elements (r, e, d), got shape {a.shape}")
    return float(a[0]), float(a[1]), float(a[2])
