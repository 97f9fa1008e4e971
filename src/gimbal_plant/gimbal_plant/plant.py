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

from gimbal_plant.base import BaseSample
from gimbal_plant.dynamics import accelerations_fast, flat_inertia, mass_matrix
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


GRID = 1024  # elevation grid points per turn for the frozen mass matrix of the linear part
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
        eta, eps, eta_d, eps_d, i_az, i_el, los_e, los_d = self.state
        p = self.params
        ma, me = p.motor_azimuth, p.motor_elevation
        k_el, theta_m, k_az, psi_m, _, _ = self._unbalance(base.linear_accel)
        # self._torques inlined (same operations)
        tm_az = ma.torque_constant * i_az
        tm_el = me.torque_constant * i_el
        ts_el = k_el * math.cos(theta_m + eps + p.inner.cg_angle)  # eq (15)
        ts_az = k_az * math.cos(psi_m + eta + p.outer.cg_angle)
        t_az = tm_az + ts_az + friction_torque(ma, eta_d)
        t_el = tm_el + ts_el + friction_torque(me, eps_d)
        wpi, wpj, wpk = base.omega
        dpi, dpj, dpk = base.omega_dot
        a = self._a
        hdd, edd, war, wae, wad, wbn, wbe = accelerations_fast(
            a, self._b, eta, eps, eta_d, eps_d, wpi, wpj, wpk, dpi, dpj, dpk, t_az, t_el
        )
        se, ce = math.sin(eps), math.cos(eps)
        j_eq = self._b[2] + a[0] * se * se + a[2] * ce * ce - a[4] * math.sin(2.0 * eps)  # (A.6)
        wbk = wpk + eta_d
        dw_bk = dpk + hdd  # (4c)
        ch, sh = math.cos(eta), math.sin(eta)
        dw_ae = -sh * dpi + ch * dpj - wbn * eta_d + edd  # (5b) differentiated
        return PlantOutputs(
            eta, eps, eta_d, eps_d, (war, wae, wad), (wbn, wbe, wbk), i_az, i_el, tm_az, tm_el,
            j_eq * dw_bk - t_az,  # disturbance_dynamic_az: T_d of (A.5)
            a[1] * dw_ae - t_el,  # disturbance_dynamic_el: T_D-EL of (B.4)/(B.5)
            ts_az, ts_el, los_e, los_d,
        )  # fmt: skip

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
        hh = 0.5 * h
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
        kt_az, kt_el = ma.torque_constant, me.torque_constant
        b_az, b_el = ma.viscous_friction, me.viscous_friction
        c_az, c_el = ma.coulomb_friction, me.coulomb_friction
        s_az, s_el = ma.coulomb_smoothing_rate, me.coulomb_smoothing_rate
        ar, ae, ad, are, ard, ade = self._a
        bn, be, bk, bne, bnk, bke = self._b
        nar, nare, nard = -ar, -are, -ard
        cos, sin, tanh = math.cos, math.sin, math.tanh
        two_pi = 2.0 * math.pi
        mi11 = mi12 = mi21 = mi22 = 0.0  # M(eps_g)^-1 of the current substep (set below)

        def nl(
            eta: float,
            eps: float,
            eta_d: float,
            eps_d: float,
            i_az: float,
            i_el: float,
            wpi: float,
            wpj: float,
            wpk: float,
        ) -> tuple[float, float, float, float]:
            """Nonlinear remainder (eta_dd, eps_dd rows) and (w_Ae, w_Ad): accelerations_fast inlined
            (same operations in the same order, so bit-identical to it)."""
            ta = kt_az * i_az - b_az * eta_d
            te = kt_el * i_el - b_el * eps_d
            t_az = ta + k_az * cos(ph_az + eta)
            t_el = te + k_el * cos(ph_el + eps)
            if c_az > 0.0:
                t_az -= c_az * tanh(eta_d / s_az)
            if c_el > 0.0:
                t_el -= c_el * tanh(eps_d / s_el)
            ch, sh = cos(eta), sin(eta)
            ce, se = cos(eps), sin(eps)
            nsh = -sh
            wbn = ch * wpi + sh * wpj  # eq (4)
            wbe = nsh * wpi + ch * wpj
            wbk = wpk + eta_d
            cb1 = ch * wdi + sh * wdj + wbe * eta_d
            cb2 = nsh * wdi + ch * wdj - wbn * eta_d
            war = ce * wbn - se * wbk  # eq (5)
            wae = wbe + eps_d
            wad = se * wbn + ce * wbk
            ca1 = ce * cb1 - se * wdk - wad * eps_d
            ca3 = se * cb1 + ce * wdk + war * eps_d
            hr = ar * war + are * wae + ard * wad
            he = are * war + ae * wae + ade * wad
            hd = ard * war + ade * wae + ad * wad
            tr = ar * ca1 + are * cb2 + ard * ca3 + wae * hd - wad * he
            tq = are * ca1 + ae * cb2 + ade * ca3 + wad * hr - war * hd
            td = ard * ca1 + ade * cb2 + ad * ca3 + war * he - wae * hr
            hbn = bn * wbn + bne * wbe + bnk * wbk
            hbe = bne * wbn + be * wbe + bke * wbk
            tbk = bnk * cb1 + bke * cb2 + bk * wdk + wbn * hbe - wbe * hbn
            m11 = bk - se * (nar * se + ard * ce) + ce * (nard * se + ad * ce)  # J_eq, (A.6)
            m12 = nare * se + ade * ce
            r1 = t_az - (tbk - se * tr + ce * td)
            r2 = t_el - tq
            det = m11 * ae - m12 * m12
            hdd = (r1 * ae - m12 * r2) / det
            edd = (m11 * r2 - m12 * r1) / det
            return hdd - (mi11 * ta + mi12 * te), edd - (mi21 * ta + mi22 * te), wae, wad

        z0, z1, z2, z3, z4, z5, le, ld = x
        for j in range(n):
            g = round((z1 % two_pi) / two_pi * GRID) % GRID
            cf = self._flat.get((h, g))
            if cf is None:
                cf = self._flat_coeffs(h, g)
            # E(h/2), (h/2) phi1(hL/2), E(h), F1, F2, F3, h phi1(hL): the used columns, row-major (see
            # _flat_coeffs); M(eps_g)^-1. Columns 0, 1 of E are exactly the unit vectors (L has zero
            # columns for eta, eps), so those products are left out: bit-identical.
            (
                a02,
                a03,
                a04,
                a05,
                a12,
                a13,
                a14,
                a15,
                a22,
                a23,
                a24,
                a25,
                a32,
                a33,
                a34,
                a35,
                a42,
                a43,
                a44,
                a45,
                a52,
                a53,
                a54,
                a55,
                e02,
                e03,
                e04,
                e05,
                e12,
                e13,
                e14,
                e15,
                e22,
                e23,
                e24,
                e25,
                e32,
                e33,
                e34,
                e35,
                e42,
                e43,
                e44,
                e45,
                e52,
                e53,
                e54,
                e55,
                p02,
                p03,
                p04,
                p05,
                p12,
                p13,
                p14,
                p15,
                p22,
                p23,
                p24,
                p25,
                p32,
                p33,
                p34,
                p35,
                p42,
                p43,
                p44,
                p45,
                p52,
                p53,
                p54,
                p55,
                f02,
                f03,
                f12,
                f13,
                f22,
                f23,
                f32,
                f33,
                f42,
                f43,
                f52,
                f53,
                h02,
                h03,
                h12,
                h13,
                h22,
                h23,
                h32,
                h33,
                h42,
                h43,
                h52,
                h53,
                k02,
                k03,
                k12,
                k13,
                k22,
                k23,
                k32,
                k33,
                k42,
                k43,
                k52,
                k53,
                q04,
                q05,
                q14,
                q15,
                q24,
                q25,
                q34,
                q35,
                q44,
                q45,
                q54,
                q55,
                mi11,
                mi12,
                mi21,
                mi22,
            ) = cf
            # base rate at t0, t0 + h/2, t0 + h
            t0 = j * h
            wi0, wj0, wk0 = w0i + wdi * t0, w0j + wdj * t0, w0k + wdk * t0
            t1 = t0 + hh
            wi1, wj1, wk1 = w0i + wdi * t1, w0j + wdj * t1, w0k + wdk * t1
            t2 = t0 + h
            wi2, wj2, wk2 = w0i + wdi * t2, w0j + wdj * t2, w0k + wdk * t2
            # constant (voltage) forcing: (h/2) phi1(hL/2) g and h phi1(hL) g, g = (0,0,0,0,f_az,f_el)
            u0 = p04 * f_az + p05 * f_el
            u1 = p14 * f_az + p15 * f_el
            u2 = p24 * f_az + p25 * f_el
            u3 = p34 * f_az + p35 * f_el
            u4 = p44 * f_az + p45 * f_el
            u5 = p54 * f_az + p55 * f_el
            nu0, nu1, nu2, nu3 = nl(z0, z1, z2, z3, z4, z5, wi0, wj0, wk0)
            ez0 = z0 + a02 * z2 + a03 * z3 + a04 * z4 + a05 * z5
            ez1 = z1 + a12 * z2 + a13 * z3 + a14 * z4 + a15 * z5
            ez2 = a22 * z2 + a23 * z3 + a24 * z4 + a25 * z5
            ez3 = a32 * z2 + a33 * z3 + a34 * z4 + a35 * z5
            ez4 = a42 * z2 + a43 * z3 + a44 * z4 + a45 * z5
            ez5 = a52 * z2 + a53 * z3 + a54 * z4 + a55 * z5
            s0 = ez0 + (p02 * nu0 + p03 * nu1) + u0
            s1 = ez1 + (p12 * nu0 + p13 * nu1) + u1
            s2 = ez2 + (p22 * nu0 + p23 * nu1) + u2
            s3 = ez3 + (p32 * nu0 + p33 * nu1) + u3
            s4 = ez4 + (p42 * nu0 + p43 * nu1) + u4
            s5 = ez5 + (p52 * nu0 + p53 * nu1) + u5
            na0, na1, na2, na3 = nl(s0, s1, s2, s3, s4, s5, wi1, wj1, wk1)
            b0 = ez0 + (p02 * na0 + p03 * na1) + u0
            b1 = ez1 + (p12 * na0 + p13 * na1) + u1
            b2 = ez2 + (p22 * na0 + p23 * na1) + u2
            b3 = ez3 + (p32 * na0 + p33 * na1) + u3
            b4 = ez4 + (p42 * na0 + p43 * na1) + u4
            b5 = ez5 + (p52 * na0 + p53 * na1) + u5
            nb0, nb1, nb2, nb3 = nl(b0, b1, b2, b3, b4, b5, wi1, wj1, wk1)
            d0 = 2.0 * nb0 - nu0
            d1 = 2.0 * nb1 - nu1
            c0 = (s0 + a02 * s2 + a03 * s3 + a04 * s4 + a05 * s5) + (p02 * d0 + p03 * d1) + u0
            c1 = (s1 + a12 * s2 + a13 * s3 + a14 * s4 + a15 * s5) + (p12 * d0 + p13 * d1) + u1
            c2 = (a22 * s2 + a23 * s3 + a24 * s4 + a25 * s5) + (p22 * d0 + p23 * d1) + u2
            c3 = (a32 * s2 + a33 * s3 + a34 * s4 + a35 * s5) + (p32 * d0 + p33 * d1) + u3
            c4 = (a42 * s2 + a43 * s3 + a44 * s4 + a45 * s5) + (p42 * d0 + p43 * d1) + u4
            c5 = (a52 * s2 + a53 * s3 + a54 * s4 + a55 * s5) + (p52 * d0 + p53 * d1) + u5
            nc0, nc1, nc2, nc3 = nl(c0, c1, c2, c3, c4, c5, wi2, wj2, wk2)
            d0 = na0 + nb0
            d1 = na1 + nb1
            n0 = (
                (z0 + e02 * z2 + e03 * z3 + e04 * z4 + e05 * z5)
                + (f02 * nu0 + f03 * nu1)
                + (h02 * d0 + h03 * d1)
                + (k02 * nc0 + k03 * nc1)
                + q04 * f_az
                + q05 * f_el
            )
            n1 = (
                (z1 + e12 * z2 + e13 * z3 + e14 * z4 + e15 * z5)
                + (f12 * nu0 + f13 * nu1)
                + (h12 * d0 + h13 * d1)
                + (k12 * nc0 + k13 * nc1)
                + q14 * f_az
                + q15 * f_el
            )
            n2 = (
                (e22 * z2 + e23 * z3 + e24 * z4 + e25 * z5)
                + (f22 * nu0 + f23 * nu1)
                + (h22 * d0 + h23 * d1)
                + (k22 * nc0 + k23 * nc1)
                + q24 * f_az
                + q25 * f_el
            )
            n3 = (
                (e32 * z2 + e33 * z3 + e34 * z4 + e35 * z5)
                + (f32 * nu0 + f33 * nu1)
                + (h32 * d0 + h33 * d1)
                + (k32 * nc0 + k33 * nc1)
                + q34 * f_az
                + q35 * f_el
            )
            n4 = (
                (e42 * z2 + e43 * z3 + e44 * z4 + e45 * z5)
                + (f42 * nu0 + f43 * nu1)
                + (h42 * d0 + h43 * d1)
                + (k42 * nc0 + k43 * nc1)
                + q44 * f_az
                + q45 * f_el
            )
            n5 = (
                (e52 * z2 + e53 * z3 + e54 * z4 + e55 * z5)
                + (f52 * nu0 + f53 * nu1)
                + (h52 * d0 + h53 * d1)
                + (k52 * nc0 + k53 * nc1)
                + q54 * f_az
                + q55 * f_el
            )
            z0, z1, z2, z3, z4, z5 = n0, n1, n2, n3, n4, n5
            le += h / 6.0 * (nu2 + 2.0 * (na2 + nb2) + nc2)
            ld += h / 6.0 * (nu3 + 2.0 * (na3 + nb3) + nc3)
        self.state = PlantState(z0, z1, z2, z3, z4, z5, le, ld)
        return self.state
