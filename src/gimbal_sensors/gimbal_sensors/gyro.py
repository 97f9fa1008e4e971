"""Rate gyro on the inner gimbal: eq (18) per axis (r, e, d), discretized exactly (ZOH).

Per axis x = [y, y'], x' = A x + B u with A = [[0, 1], [-wn^2, -2 zeta wn]], B = [0, wn^2],
y = C x, C = [1, 0]. With the true rate u held over a sample (ZOH), x_{k+1} = Phi x_k + Gam u_k,
Phi = expm(A dt), Gam = int_0^dt expm(A s) ds B (one augmented matrix exponential). y_{k+1} = C x_{k+1}
depends on inputs up to k only (strictly proper), so the measurement of step k+1 is ready when
step k's true rate is. Measurement = quantize(sat((1 + sf) y + bias + bias_instability + arw)),
then the sensor electronics' transport delay per axis (``delay_samples``, gimbal_common.delay_line:
sample j publishes the measurement of sample j - n, the measurement of sample 0 before it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from types import ModuleType

import numpy as np

from gimbal_common import delay_line
from gimbal_sensors import compiled, kernels
from gimbal_sensors.params import GyroParams

DEG = math.pi / 180.0


def expm(a: np.ndarray) -> np.ndarray:
    """e^A by scaling and squaring of a degree-18 Taylor polynomial, numpy only: importing
    scipy.linalg cost the gyro's node process 0.4 s of CPU at start-up (bench/: it was the last node
    of the graph to be up), for one 3x3 exponential."""
    norm = float(np.abs(a).sum(axis=0).max())
    s = max(0, math.ceil(math.log2(norm / 0.25))) if norm > 0.25 else 0
    x = a / 2.0**s
    term = np.eye(a.shape[0])
    out = term.copy()
    for k in range(1, 19):
        term = term @ x / k
        out += term
    for _ in range(s):
        out = out @ out
    return out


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
    """Three-axis rate gyro (r, e, d), rad/s in and out. Deterministic for a given seed.

    A holder: ``kernel_params`` (gimbal_sensors.kernels.G_*) and ``state`` (S_*) for the kernels
    gyro_init and gyro_step, which it calls with the draws of its seeded generator (compiled ahead
    of time where they are built: gimbal_sensors.compiled, the same numbers; else interpreted), and
    ``line``: the output's delay lines (r, e, d; gimbal_common.delay_line)."""

    def __init__(self, params: GyroParams | None = None, dt: float = 1e-3, seed: int = 0) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt: must be a finite period > 0, got {dt!r}")
        self.params = params or GyroParams()
        self.dt = dt
        self.seed = seed
        self.kernel_params = _packed(self.params, dt)
        self._step_draws = kernels.gyro_step_draws(self.kernel_params)
        self.reset()

    def reset(self) -> None:
        """Back to the state before initial_output(); the noise sequence restarts from the seed."""
        self._rng = np.random.default_rng(self.seed)
        self.state: tuple[float, ...] = (0.0,) * kernels.N_GYRO_STATE
        d = self.params.delay_samples
        self.line = delay_line.new_lines((d.r, d.e, d.d))
        # new_lines' layout: each line's head is its length, so the heads are 0 exactly without a delay
        self._delayed = self.line[0] != 0.0 or self.line[1] != 0.0 or self.line[2] != 0.0

    @property
    def filter_state(self) -> np.ndarray:
        """Copy of the (3, 2) state [y, y'] per axis (r, e, d)."""
        return np.array(self.state[: kernels.S_VD + 1]).reshape(3, 2)

    def draw_noise(self, count: int) -> list[float]:
        """The next ``count`` standard-normal draws of this gyro's generator (the kernels' noise)."""
        return self._rng.standard_normal(count).tolist() if count else []

    def initial_output(self, true_rate3: Sequence[float]) -> tuple[float, float, float]:
        """y_0 for the true rate at step 0: filter at rest, or at the steady state of that rate."""
        ur, ue, ud = _vec3(true_rate3)
        par, k = self.kernel_params, sensor_kernels()
        noise = self._draws(k, kernels.gyro_init_draws(par))
        self.state, y, _ = k.gyro_init(par, ur, ue, ud, noise, 0)
        delay_line.fill3(self.line, y[0], y[1], y[2])  # before sample 0 the output was y_0
        return y

    def step(self, true_rate3: Sequence[float]) -> tuple[float, float, float]:
        """Advance one sample with true_rate3 (step k) held; return the measurement y_{k+1}."""
        ur, ue, ud = _vec3(true_rate3)
        par, k = self.kernel_params, sensor_kernels()
        noise = self._draws(k, self._step_draws)
        self.state, y, _ = k.gyro_step(par, self.state, ur, ue, ud, noise, 0)
        if not self._delayed:  # delay3 of no delay: y itself
            return y[0], y[1], y[2]
        return delay_line.delay3(self.line, y[0], y[1], y[2])

    def _draws(self, k: ModuleType, count: int) -> np.ndarray | list[float]:
        """The next ``count`` draws as the kernels of ``k`` take them (compiled: an array)."""
        return self.draw_noise(count) if k is kernels else draws_array(self._rng, count)


NO_DRAWS = np.empty(0)  # what a compiled kernel that draws nothing is given


def draws_array(rng: np.random.Generator, count: int) -> np.ndarray:
    """The next ``count`` standard-normal draws of ``rng`` as a compiled kernel takes them (the same
    numbers as ``.tolist()`` of them: gimbal_sensors.compiled)."""
    return rng.standard_normal(count) if count else NO_DRAWS


_KERNELS: ModuleType | None = None


def sensor_kernels() -> ModuleType:
    """The module whose gyro and pick-off kernels the sensors call: the compiled one where it is
    built (gimbal_sensors.compiled), gimbal_sensors.kernels otherwise (looked up once a process)."""
    global _KERNELS
    if _KERNELS is None:
        _KERNELS = compiled.kernels() or kernels
    return _KERNELS


# pack_params of the last few parameter objects, by the object's identity (they are frozen): the
# gyros of a study's runs, each built anew, share their parameters (the ZOH matrices' exponential).
_PACKED: dict[tuple[int, float], tuple[GyroParams, tuple[float, ...]]] = {}


def _packed(p: GyroParams, dt: float) -> tuple[float, ...]:
    key = (id(p), dt)
    got = _PACKED.get(key)
    if got is None or got[0] is not p:
        if len(_PACKED) >= 8:
            del _PACKED[next(iter(_PACKED))]
        got = _PACKED[key] = (p, pack_params(p, dt))
    return got[1]


def pack_params(p: GyroParams, dt: float) -> tuple[float, ...]:
    """The gyro's parameters for sample period dt in the kernels' layout (kernels.G_*)."""
    k = kernels
    par = [0.0] * k.N_GYRO_PARAMS
    phi, gam = zoh_matrices(p.natural_frequency, p.damping_ratio, dt)
    (par[k.G_P00], par[k.G_P01]), (par[k.G_P10], par[k.G_P11]) = phi.tolist()
    par[k.G_G0], par[k.G_G1] = gam.tolist()
    par[k.G_SCALE : k.G_SCALE + 3] = (1.0 + np.asarray(p.scale_factor_error)).tolist()
    par[k.G_BIAS : k.G_BIAS + 3] = (np.asarray(p.bias_dps) * DEG).tolist()
    # ARW N deg/sqrt(h) -> N * pi/180 / 60 rad/sqrt(s); white rate noise std per sample N/sqrt(dt).
    par[k.G_ARW_STD] = p.arw_deg_per_sqrt_h * DEG / 60.0 / math.sqrt(dt)
    bi = p.bias_instability
    sigma = bi.sigma_dps * DEG
    if bi.model == "gauss_markov":
        phi_b = math.exp(-dt / bi.correlation_time)
        std_b = sigma * math.sqrt(1.0 - phi_b**2)
    elif bi.model == "random_walk":
        phi_b, std_b = 1.0, sigma * math.sqrt(dt / bi.correlation_time)
    else:
        phi_b, std_b = 1.0, 0.0
    par[k.G_BI_PHI], par[k.G_BI_STD], par[k.G_BI_SIGMA] = phi_b, std_b, sigma
    par[k.G_LIMIT] = p.input_range_dps * DEG if p.saturate else math.inf
    par[k.G_LSB] = p.quantization_dps * DEG
    par[k.G_STEADY_START] = 1.0 if p.initial_state == "steady" else 0.0
    par[k.G_GM_START] = 1.0 if bi.model == "gauss_markov" else 0.0
    return tuple(float(v) for v in par)


def _vec3(v: Sequence[float]) -> tuple[float, float, float]:
    if isinstance(v, tuple) and len(v) == 3:
        a, b, c = v
        return float(a), float(b), float(c)
    a = np.asarray(v, dtype=float)
    if a.shape != (3,):
        raise ValueError(f"true rate must have 3 elements (r, e, d), got shape {a.shape}")
    return float(a[0]), float(a[1]), float(a[2])
