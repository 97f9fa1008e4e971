"""Rigid-body dynamics of the two-axis gimbal with base angular motion (paper eqs (1)-(14)).

Derived by Newton-Euler about the common pivot, not transcribed from the paper's expanded terms
(see docs/model.md). Frames: P (i, j, k), B (n, e, k), A (r, e, d); eq (1):
C_BP = Rz(eta)^T, C_AB = Ry(eps)^T; eqs (4), (5): w_B = C_BP w_p + eta_d k, w_A = C_AB w_B + eps_d e.

Both bodies rotate about the pivot (CG at the pivot: static unbalance is added by the caller).
  elevation (A alone, about e):          e . (A dw_A + w_A x A w_A)                         = T_el
  azimuth   (A and B together, about k): k . [B dw_B + w_B x B w_B + C_BA (A dw_A + w_A x A w_A)] = T_az
with dw_B = C_BP dw_p + (C_BP w_p) x (eta_d k) + eta_dd k and
     dw_A = C_AB dw_B + (C_AB w_B) x (eps_d e) + eps_dd e.
Both are linear in (eta_dd, eps_dd); the 2x2 mass matrix [[J_eq, m12], [m12, A_e]] (J_eq of eq (A.6),
m12 = A_de cos eps - A_re sin eps) is positive definite for any eps, so nothing divides by cos eps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

K_AXIS = np.array([0.0, 0.0, 1.0])
E_AXIS = np.array([0.0, 1.0, 0.0])


def c_bp(eta: float) -> NDArray[np.float64]:
    """Transformation P -> B, eq (1)."""
    c, s = math.cos(eta), math.sin(eta)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def c_ab(eps: float) -> NDArray[np.float64]:
    """Transformation B -> A, eq (1)."""
    c, s = math.cos(eps), math.sin(eps)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def body_rates(
    eta: float, eps: float, eta_d: float, eps_d: float, w_p: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Inertial rates of B (n, e, k) and A (r, e, d), eqs (4) and (5)."""
    w_b = c_bp(eta) @ np.asarray(w_p, dtype=float) + eta_d * K_AXIS
    w_a = c_ab(eps) @ w_b + eps_d * E_AXIS
    return w_b, w_a


def _accel_parts(
    eta: float, eps: float, eta_d: float, eps_d: float, w_p: ArrayLike, w_p_dot: ArrayLike
) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
    """w_B, w_A and the joint-acceleration-free parts c_B, c_A of dw_B, dw_A; a_k = C_AB k."""
    cbp, cab = c_bp(eta), c_ab(eps)
    w_p = np.asarray(w_p, dtype=float)
    wb_p = cbp @ w_p
    w_b = wb_p + eta_d * K_AXIS
    w_a = cab @ w_b + eps_d * E_AXIS
    c_b = cbp @ np.asarray(w_p_dot, dtype=float) + np.cross(wb_p, eta_d * K_AXIS)
    c_a = cab @ c_b + np.cross(cab @ w_b, eps_d * E_AXIS)
    return w_b, w_a, c_b, c_a, cab @ K_AXIS


def mass_matrix(A: ArrayLike, B: ArrayLike, eps: float) -> NDArray[np.float64]:
    """2x2 joint-space mass matrix [[J_eq (A.6), m12], [m12, A_e]] for (eta, eps)."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    a_k = c_ab(eps) @ K_AXIS
    m11 = B[2, 2] + a_k @ A @ a_k
    m12 = a_k @ A @ E_AXIS
    return np.array([[m11, m12], [m12, A[1, 1]]])


def rigid_body_accelerations(
    A: ArrayLike,
    B: ArrayLike,
    eta: float,
    eps: float,
    eta_d: float,
    eps_d: float,
    w_p: ArrayLike,
    w_p_dot: ArrayLike,
    T_az: float,
    T_el: float,
) -> tuple[float, float]:
    """Relative joint accelerations (eta_dd, eps_dd) in rad/s^2 (DESIGN.md model contract).

    A: 3x3 inertia of the inner gimbal in frame A (r, e, d); B: 3x3 inertia of the outer gimbal in
    frame B (n, e, k), kg m^2, about the pivot. w_p, w_p_dot: base inertial rate and its derivative in
    frame P. T_az: net torque on the outer gimbal about k; T_el: on the inner gimbal about e (N m).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    w_b, w_a, c_b, c_a, a_k = _accel_parts(eta, eps, eta_d, eps_d, w_p, w_p_dot)
    tau_a0 = A @ c_a + np.cross(w_a, A @ w_a)  # torque on A needed with zero joint accelerations
    tau_b0 = B @ c_b + np.cross(w_b, B @ w_b)
    rhs = np.array([T_az - (tau_b0[2] + a_k @ tau_a0), T_el - tau_a0[1]])
    m = mass_matrix(A, B, eps)
    eta_dd, eps_dd = np.linalg.solve(m, rhs)
    return float(eta_dd), float(eps_dd)


InertiaFlat = tuple[float, float, float, float, float, float]


def flat_inertia(J: ArrayLike) -> InertiaFlat:
    """(xx, yy, zz, xy, xz, yz) of a symmetric 3x3 tensor: for A (A_r, A_e, A_d, A_re, A_rd, A_de)."""
    J = np.asarray(J, dtype=float)
    return (float(J[0, 0]), float(J[1, 1]), float(J[2, 2]), float(J[0, 1]), float(J[0, 2]), float(J[1, 2]))


def accelerations_fast(
    a: Sequence[float],
    b: Sequence[float],
    eta: float,
    eps: float,
    eta_d: float,
    eps_d: float,
    wpi: float,
    wpj: float,
    wpk: float,
    dpi: float,
    dpj: float,
    dpk: float,
    t_az: float,
    t_el: float,
) -> tuple[float, float, float, float, float, float, float]:
    """Scalar-float twin of rigid_body_accelerations for the integrator's hot path.

    a = (A_r, A_e, A_d, A_re, A_rd, A_de), b = (B_n, B_e, B_k, B_ne, B_nk, B_ke).
    Returns (eta_dd, eps_dd, w_Ar, w_Ae, w_Ad, w_Bn, w_Be); w_Bk = wpk + eta_d.
    """
    ar, ae, ad, are, ard, ade = a
    bn, be, bk, bne, bnk, bke = b
    ch, sh = math.cos(eta), math.sin(eta)
    ce, se = math.cos(eps), math.sin(eps)
    # eq (4)
    wbn = ch * wpi + sh * wpj
    wbe = -sh * wpi + ch * wpj
    wbk = wpk + eta_d
    # c_B = C_BP dw_p + (C_BP w_p) x (eta_d k)
    cb1 = ch * dpi + sh * dpj + wbe * eta_d
    cb2 = -sh * dpi + ch * dpj - wbn * eta_d
    cb3 = dpk
    # eq (5)
    war = ce * wbn - se * wbk
    wae = wbe + eps_d
    wad = se * wbn + ce * wbk
    # c_A = C_AB c_B + (C_AB w_B) x (eps_d e)
    ca1 = ce * cb1 - se * cb3 - wad * eps_d
    ca2 = cb2
    ca3 = se * cb1 + ce * cb3 + war * eps_d
    # A-body torque at zero joint acceleration: A c_A + w_A x A w_A
    hr = ar * war + are * wae + ard * wad
    he = are * war + ae * wae + ade * wad
    hd = ard * war + ade * wae + ad * wad
    tr = ar * ca1 + are * ca2 + ard * ca3 + wae * hd - wad * he
    te = are * ca1 + ae * ca2 + ade * ca3 + wad * hr - war * hd
    td = ard * ca1 + ade * ca2 + ad * ca3 + war * he - wae * hr
    # B-body k-torque at zero joint acceleration: k . (B c_B + w_B x B w_B)
    hbn = bn * wbn + bne * wbe + bnk * wbk
    hbe = bne * wbn + be * wbe + bke * wbk
    tbk = bnk * cb1 + bke * cb2 + bk * cb3 + wbn * hbe - wbe * hbn
    # mass matrix: a_k = C_AB k = (-se, 0, ce)
    akr = -ar * se + ard * ce
    ake = -are * se + ade * ce
    akd = -ard * se + ad * ce
    m11 = bk - se * akr + ce * akd  # J_eq, eq (A.6)
    m12 = ake
    r1 = t_az - (tbk - se * tr + ce * td)
    r2 = t_el - te
    det = m11 * ae - m12 * m12
    eta_dd = (r1 * ae - m12 * r2) / det
    eps_dd = (m11 * r2 - m12 * r1) / det
    return eta_dd, eps_dd, war, wae, wad, wbn, wbe


def kinetic_energy(A: ArrayLike, B: ArrayLike, w_a: ArrayLike, w_b: ArrayLike) -> float:
    """Kinetic energy of both gimbals, eqs (6)-(8)."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    w_a = np.asarray(w_a, dtype=float)
    w_b = np.asarray(w_b, dtype=float)
    return 0.5 * float(w_a @ A @ w_a + w_b @ B @ w_b)
