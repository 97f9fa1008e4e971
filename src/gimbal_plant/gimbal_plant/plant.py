"""The gimbal plant: rigid body (dynamics.py) + DC motors (motor.py) + static unbalance (eq (15)),
advanced one control step at a time with zero-order-hold voltages.

State x = (eta, eps, eta_d, eps_d, i_az, i_el, los_e, los_d), los_e/los_d the integrated inertial
LOS angles (d los_e/dt = w_Ae, d los_d/dt = w_Ad: the angle receiver's truth).

Integrator: exponential RK4 of Cox and Matthews (ETDRK4). With z = (eta, eps, eta_d, eps_d, i_az, i_el)
  dz/dt = L(eps_g) z + (0, 0, n(x, t), u/L_a)
where L(eps_g) holds the motors exactly (L_a di/dt = u - R i - K_e q_dot) and the joint accelerations
M(eps_g)^-1 (K_t i - b q_dot) with the 2x2 mass matrix M of dynamics.mass_matrix frozen at the grid
point eps_g nearest to the step's initial elevation (grid of 2 pi / 1024; its matrix exponentials
and phi-functions are computed once per grid point and cached). The remainder
n = q_dd(exact rigid body) - M(eps_g)^-1 (K_t i - b q_dot) carries base motion, gyroscopic coupling,
unbalance, Coulomb friction and the tiny mass-matrix change within the step, so the stiff electrical
pole (-1486 rad/s) is integrated exactly. The LOS angles use classical RK4 (the same scheme with L = 0).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from gimbal_plant import kernels
from gimbal_plant.base import BaseSample
from gimbal_plant.dynamics import accelerations_fast, flat_inertia, mass_matrix
from gimbal_plant.kernels import GRID
from gimbal_plant.motor import applied_voltage, friction_torque
from gimbal_plant.params import PlantParams
from gimbal_plant.unbalance import plane_components


class PlantState(NamedTuple):
    eta: float
    eps: float
    eta_d: float
    eps_d: float
    i_az: float
    i_el: float
    los_e: float
    los_d: float


class PlantOutputs(NamedTuple):
    """Plant outputs for one instant (rad, rad/s, A, N m). omega_A = (w_Ar, w_Ae, w_Ad) in frame A,
    omega_B = (w_Bn, w_Be, w_Bk) in frame B. Disturbances: dynamic (cross coupling, B.5 / A.5) and
    static unbalance (eq (15)), about k (azimuth) and e (elevation). Immutable (a NamedTuple: built
    once per step, ~5x cheaper than a frozen dataclass)."""

    eta: float
    eps: float
    eta_d: float
    eps_d: float
    omega_A: tuple[float, float, float]
    omega_B: tuple[float, float, float]
    current_az: float
    current_el: float
    torque_motor_az: float
    torque_motor_el: float
    disturbance_dynamic_az: float
    disturbance_dynamic_el: float
    disturbance_static_az: float
    disturbance_static_el: float
    los_angle_e: float
    los_angle_d: float


def _mv6(m: tuple[float, ...], x: tuple[float, ...]) -> tuple[float, ...]:
    """6x6 row-major matrix times vector, unrolled for speed."""
    x0, x1, x2, x3, x4, x5 = x
    return (
        m[0] * x0 + m[1] * x1 + m[2] * x2 + m[3] * x3 + m[4] * x4 + m[5] * x5,
        m[6] * x0 + m[7] * x1 + m[8] * x2 + m[9] * x3 + m[10] * x4 + m[11] * x5,
        m[12] * x0 + m[13] * x1 + m[14] * x2 + m[15] * x3 + m[16] * x4 + m[17] * x5,
        m[18] * x0 + m[19] * x1 + m[20] * x2 + m[21] * x3 + m[22] * x4 + m[23] * x5,
        m[24] * x0 + m[25] * x1 + m[26] * x2 + m[27] * x3 + m[28] * x4 + m[29] * x5,
        m[30] * x0 + m[31] * x1 + m[32] * x2 + m[33] * x3 + m[34] * x4 + m[35] * x5,
    )


def _mv_q(m: tuple[float, ...], n2: float, n3: float) -> tuple[float, ...]:
    """6x6 matrix times (0, 0, n2, n3, 0, 0): the nonlinear part lives in the rate rows only."""
    return (
        m[2] * n2 + m[3] * n3,
        m[8] * n2 + m[9] * n3,
        m[14] * n2 + m[15] * n3,
        m[20] * n2 + m[21] * n3,
        m[26] * n2 + m[27] * n3,
        m[32] * n2 + m[33] * n3,
    )


# ETDRK4 coefficients per (linear-part parameters, h, grid point), shared by all plants in a process
_COEFF_CACHE: dict[tuple, tuple[EtdCoefficients, tuple[float, ...]]] = {}


def _inv2(m: np.ndarray) -> np.ndarray:
    det = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    return np.array([[m[1, 1], -m[0, 1]], [-m[1, 0], m[0, 0]]]) / det


def linear_matrix(params: PlantParams, eps_g: float) -> np.ndarray:
    """6x6 linear part L(eps_g) for z = (eta, eps, eta_d, eps_d, i_az, i_el)."""
    a, b = params.body_inertias()
    minv = _inv2(mass_matrix(a, b, eps_g))
    ma, me = params.motor_azimuth, params.motor_elevation
    lin = np.zeros((6, 6))
    lin[0, 2] = lin[1, 3] = 1.0
    lin[2:4, 4:6] = minv @ np.diag([ma.torque_constant, me.torque_constant])
    lin[2:4, 2:4] = -minv @ np.diag([ma.viscous_friction, me.viscous_friction])
    lin[4, 2] = -ma.back_emf_constant / ma.inductance
    lin[4, 4] = -ma.resistance / ma.inductance
    lin[5, 3] = -me.back_emf_constant / me.inductance
    lin[5, 5] = -me.resistance / me.inductance
    return lin


def _expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a degree-18 Taylor polynomial (matmuls only:
    scipy's expm calls threaded LAPACK, ~100x slower on a loaded 2-core machine for these sizes)."""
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


def _phi(lin: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """e^{hL}, h phi1(hL), h phi2(hL), h phi3(hL) from one augmented matrix exponential."""
    n = lin.shape[0]
    aug = np.zeros((4 * n, 4 * n))
    aug[:n, :n] = lin * h
    for k in range(3):
        aug[k * n : (k + 1) * n, (k + 1) * n : (k + 2) * n] = np.eye(n)
    ex = _expm(aug)
    blocks = [ex[:n, k * n : (k + 1) * n] for k in range(4)]
    return blocks[0], h * blocks[1], h * blocks[2], h * blocks[3]


class EtdCoefficients(NamedTuple):
    """Row-major 6x6 floats for one (h, eps_g): E(h/2), P = (h/2) phi1(hL/2), E(h), F1, F2, F3 and
    Phi = h phi1(hL) (weight of a constant forcing)."""

    e2: tuple[float, ...]
    p2: tuple[float, ...]
    e: tuple[float, ...]
    f1: tuple[float, ...]
    f2: tuple[float, ...]
    f3: tuple[float, ...]
    phi: tuple[float, ...]


def etd_coefficients(lin: np.ndarray, h: float) -> EtdCoefficients:
    e2, p2, _, _ = _phi(lin, h / 2.0)
    e, p1, p2h, p3h = _phi(lin, h)
    # Cox & Matthews (2002): z+ = E z + F1 N(z) + F2 (N(a) + N(b)) + F3 N(c) with
    # F1 = h (phi1 - 3 phi2 + 4 phi3), F2 = 2 h (phi2 - 2 phi3), F3 = h (4 phi3 - phi2)
    f1 = p1 - 3.0 * p2h + 4.0 * p3h
    f2 = 2.0 * (p2h - 2.0 * p3h)
    f3 = 4.0 * p3h - p2h
    return EtdCoefficients(*(tuple(float(v) for v in m.ravel()) for m in (e2, p2, e, f1, f2, f3, p1)))


class GimbalPlant:
    """Two-axis gimbal plant core (no ROS). ``step`` advances one control step with ZOH voltages."""

    def __init__(self, params: PlantParams | None = None) -> None:
        self.params = params if params is not None else PlantParams()
        p = self.params
        a, b = p.body_inertias()
        self.inertia_A = a
        self.inertia_B = b
        self._a = flat_inertia(a)
        self._b = flat_inertia(b)
        ma, me = p.motor_azimuth, p.motor_elevation
        self._motor_const = (
            ma.torque_constant, me.torque_constant, ma.viscous_friction, me.viscous_friction,
            ma.coulomb_friction, me.coulomb_friction, ma.coulomb_smoothing_rate, me.coulomb_smoothing_rate,
        )  # fmt: skip
        self._lin_key = (
            self._a,
            self._b,
            tuple(
                (m.torque_constant, m.back_emf_constant, m.resistance, m.inductance, m.viscous_friction)
                for m in (ma, me)
            ),
        )
        self.last_applied_voltage = (0.0, 0.0)
        self._flat: dict[tuple[float, int], tuple[float, ...]] = {}  # (h, g) -> _flat_coeffs
        self._unb_in: object = None  # last base linear acceleration seen, and its _unbalance terms
        self._unb: tuple[float, float, float, float, float, float] = (0.0,) * 6
        self.reset()

    # --- state ----------------------------------------------------------------------------
    def reset(
        self,
        eta: float | None = None,
        eps: float | None = None,
        eta_d: float | None = None,
        eps_d: float | None = None,
        i_az: float = 0.0,
        i_el: float = 0.0,
        los_e: float = 0.0,
        los_d: float = 0.0,
    ) -> None:
        """Set the state; joint values default to params.initial, currents and LOS angles to 0."""
        ini = self.params.initial
        self.state = PlantState(
            float(ini.azimuth if eta is None else eta),
            float(ini.elevation if eps is None else eps),
            float(ini.azimuth_rate if eta_d is None else eta_d),
            float(ini.elevation_rate if eps_d is None else eps_d),
            float(i_az),
            float(i_el),
            float(los_e),
            float(los_d),
        )
        self.last_applied_voltage = (0.0, 0.0)

    # --- right-hand side ------------------------------------------------------------------
    def _torques(
        self, eta: float, eps: float, eta_d: float, eps_d: float, i_az: float, i_el: float, acc: tuple
    ) -> tuple[float, float, float, float, float, float]:
        """Motor, friction and static-unbalance torques: (t_az, t_el, tm_az, tm_el, ts_az, ts_el)."""
        p = self.params
        ma, me = p.motor_azimuth, p.motor_elevation
        a_v, theta_m, a_h, psi_m = acc
        tm_az = ma.torque_constant * i_az
        tm_el = me.torque_constant * i_el
        # eq (15)
        ts_el = p.inner.mass * a_v * p.inner.cg_offset * math.cos(theta_m + eps + p.inner.cg_angle)
        ts_az = p.outer.mass * a_h * p.outer.cg_offset * math.cos(psi_m + eta + p.outer.cg_angle)
        t_az = tm_az + ts_az + friction_torque(ma, eta_d)
        t_el = tm_el + ts_el + friction_torque(me, eps_d)
        return t_az, t_el, tm_az, tm_el, ts_az, ts_el

    def derivative(
        self, x: tuple[float, ...], u_az: float, u_el: float, w_p: tuple, w_p_dot: tuple, lin_acc: tuple
    ) -> list[float]:
        """Full state derivative (for reference integrators and tests); voltages as applied."""
        eta, eps, eta_d, eps_d, i_az, i_el = x[:6]
        acc = plane_components(lin_acc)
        t_az, t_el, *_ = self._torques(eta, eps, eta_d, eps_d, i_az, i_el, acc)
        hdd, edd, _, wae, wad, _, _ = accelerations_fast(
            self._a, self._b, eta, eps, eta_d, eps_d, *w_p, *w_p_dot, t_az, t_el
        )
        ma, me = self.params.motor_azimuth, self.params.motor_elevation
        di_az = (u_az - ma.resistance * i_az - ma.back_emf_constant * eta_d) / ma.inductance
        di_el = (u_el - me.resistance * i_el - me.back_emf_constant * eps_d) / me.inductance
        return [eta_d, eps_d, hdd, edd, di_az, di_el, wae, wad]

    def _unbalance(self, linear_accel: tuple) -> tuple[float, float, float, float, float, float]:
        """eq (15) inputs (k_el, theta_m, k_az, psi_m, ph_el, ph_az): T_S-EL = k_el cos(theta_m + eps
        + theta_EL), k_el = m_EL a_v R_EL, ph_el = theta_m + theta_EL (likewise azimuth). Memoized on
        the last acceleration (usually held for many steps)."""
        la = linear_accel if type(linear_accel) is tuple else tuple(linear_accel)
        # == does not see the sign of a zero, which atan2 does when a_i < 0: recompute then.
        if la == self._unb_in and not (la[0] < 0.0 and (la[1] == 0.0 or la[2] == 0.0)):
            return self._unb
        p = self.params
        a_v, theta_m, a_h, psi_m = plane_components(linear_accel)
        k_el = p.inner.mass * a_v * p.inner.cg_offset
        k_az = p.outer.mass * a_h * p.outer.cg_offset
        u = (k_el, theta_m, k_az, psi_m, theta_m + p.inner.cg_angle, psi_m + p.outer.cg_angle)
        self._unb_in, self._unb = la, u
        return u

    # --- outputs --------------------------------------------------------------------------
    def outputs(self, base: BaseSample) -> PlantOutputs:
        """Outputs for the current state and the base sample of the same instant."""
        k_el, theta_m, k_az, psi_m, _, _ = self._unbalance(base.linear_accel)
        wpi, wpj, wpk = base.omega
        dpi, dpj, dpk = base.omega_dot
        p = self.params
        o = kernels.outputs(
            *self.state, wpi, wpj, wpk, dpi, dpj, dpk, k_el, theta_m, k_az, psi_m,
            self._motor_const, p.inner.cg_angle, p.outer.cg_angle, self._a, self._b,
        )  # fmt: skip
        return PlantOutputs(o[0], o[1], o[2], o[3], o[4:7], o[7:10], *o[10:])

    # --- integration ----------------------------------------------------------------------
    def _coeffs(self, h: float, g: int) -> tuple[EtdCoefficients, tuple[float, ...]]:
        """Coefficients for substep h at grid point g, with M(eps_g)^-1 (row-major) and K_t."""
        key = (self._lin_key, h, g)
        c = _COEFF_CACHE.get(key)
        if c is None:
            eps_g = 2.0 * math.pi * g / GRID
            lin = linear_matrix(self.params, eps_g)
            minv = _inv2(mass_matrix(self.inertia_A, self.inertia_B, eps_g))
            c = (etd_coefficients(lin, h), tuple(float(v) for v in minv.ravel()))
            _COEFF_CACHE[key] = c
        return c

    def _flat_coeffs(self, h: float, g: int) -> tuple[float, ...]:
        """The coefficients step() uses, flat: E(h/2) and E(h) columns 2-5, (h/2) phi1(hL/2) columns
        2-5, F1, F2, F3 columns 2-3, h phi1(hL) columns 4-5 (each row-major), then M(eps_g)^-1."""
        cf, mi = self._coeffs(h, g)
        for m in (cf.e2, cf.e):  # L's columns 0, 1 are zero, so E's are exactly e_0, e_1
            if any(m[6 * r + c] != (1.0 if r == c else 0.0) for r in range(6) for c in (0, 1)):
                raise ArithmeticError("ETDRK4: E(h) columns 0, 1 are not the unit vectors")
        flat: list[float] = []
        for m, cols in ((cf.e2, (2, 3, 4, 5)), (cf.e, (2, 3, 4, 5)), (cf.p2, (2, 3, 4, 5)),
                        (cf.f1, (2, 3)), (cf.f2, (2, 3)), (cf.f3, (2, 3)), (cf.phi, (4, 5))):  # fmt: skip
            flat.extend(m[6 * r + c] for r in range(6) for c in cols)
        c = (*flat, *mi)
        self._flat[(h, g)] = c
        return c

    def step(
        self, v_az: float, v_el: float, base: BaseSample, dt: float, base_next: BaseSample | None = None
    ) -> PlantState:
        """Advance one control step of dt seconds with ZOH voltages.

        Base rate within the step: w_k + w_dot_k (t - t_k) (docs/architecture.md). If ``base_next``
        (the sample of t_k+1) is given, the secant slope (w_k+1 - w_k) / dt replaces w_dot_k, so the
        base rate is continuous across steps (w_k + w_dot_k dt != w_k+1 otherwise, an O(dt) error in
        the LOS rate under base angular acceleration that changes). Linear acceleration: base's, held.
        """
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be positive and finite, got {dt!r}")
        p = self.params
        ma, me = p.motor_azimuth, p.motor_elevation
        x = self.state
        u_az = applied_voltage(ma, float(v_az), x.i_az, x.eta_d)
        u_el = applied_voltage(me, float(v_el), x.i_el, x.eps_d)
        self.last_applied_voltage = (u_az, u_el)
        n = p.integrator.substeps
        h = dt / n
        f_az = u_az / ma.inductance
        f_el = u_el / me.inductance
        # static unbalance inputs (eq (15)), held over the step
        k_el, _, k_az, _, ph_el, ph_az = self._unbalance(base.linear_accel)
        w0i, w0j, w0k = base.omega
        w0i, w0j, w0k = float(w0i), float(w0j), float(w0k)
        if base_next is None:
            wdi, wdj, wdk = base.omega_dot
            wdi, wdj, wdk = float(wdi), float(wdj), float(wdk)
        else:
            w1i, w1j, w1k = base_next.omega
            wdi, wdj, wdk = (float(w1i) - w0i) / dt, (float(w1j) - w0j) / dt, (float(w1k) - w0k) / dt
        c = (*self._motor_const, k_az, k_el, ph_az, ph_el, *self._a, *self._b)  # kernels.PLANT_CONST
        z0, z1, z2, z3, z4, z5, le, ld = x
        for j in range(n):
            g = kernels.grid_index(z1)
            cf = self._flat.get((h, g))
            if cf is None:
                cf = self._flat_coeffs(h, g)
            z0, z1, z2, z3, z4, z5, le, ld = kernels.etdrk4_substep(
                z0, z1, z2, z3, z4, z5, le, ld, j * h, h, w0i, w0j, w0k, wdi, wdj, wdk, f_az, f_el, c, cf
            )
        self.state = PlantState(z0, z1, z2, z3, z4, z5, le, ld)
        return self.state
