"""The plant's per-step arithmetic as plain functions of floats and float tuples.

GimbalPlant (and so the plant node) runs these in the interpreter; the compiled engine
(gimbal_ws.compiled) compiles these very functions with numba, so both execute the same operations
in the same order. Rules for this module: scalars and homogeneous float tuples (or 1-D float arrays
where a tuple is unpacked) in, tuples of floats out; math only; no raising, no objects.

Constant tuples:
  PLANT_CONST = (kt_az, kt_el, b_az, b_el, c_az, c_el, s_az, s_el,   motor torque constants, viscous
                 k_az, k_el, ph_az, ph_el,                           and Coulomb friction, smoothing;
                 ar, ae, ad, are, ard, ade,                          eq (15) inputs (held per step);
                 bn, be, bk, bne, bnk, bke)                          inertias of A and B (flat)
  coefficients: the 124 floats of GimbalPlant._flat_coeffs for one (h, grid point).
"""

from __future__ import annotations

import math

from gimbal_plant.dynamics import accelerations_fast

GRID = 1024  # elevation grid points per turn for the frozen mass matrix of the linear part
TWO_PI = 2.0 * math.pi


def grid_index(eps: float) -> int:
    """Grid point nearest to the elevation eps (of GRID per turn)."""
    return round((eps % TWO_PI) / TWO_PI * GRID) % GRID


def clip_voltage(
    u_cmd: float, voltage_limit: float, current_limit: float, resistance: float, back_emf: float,
    q_dot: float,
) -> float:  # fmt: skip
    """Voltage the drive applies over the next step: voltage clip, then the optional current foldback
    (motor.applied_voltage)."""
    u = min(max(u_cmd, -voltage_limit), voltage_limit)
    if current_limit > 0.0:
        emf = back_emf * q_dot
        hi = resistance * current_limit + emf
        lo = -resistance * current_limit + emf
        u = min(max(u, lo), hi)
        u = min(max(u, -voltage_limit), voltage_limit)
    return u


def friction(viscous: float, coulomb: float, smoothing_rate: float, q_dot: float) -> float:
    """Viscous plus smoothed Coulomb friction torque on the joint, N m (motor.friction_torque)."""
    t = -viscous * q_dot
    if coulomb > 0.0:
        t -= coulomb * math.tanh(q_dot / smoothing_rate)
    return t


def remainder(
    eta: float, eps: float, eta_d: float, eps_d: float, i_az: float, i_el: float,
    wpi: float, wpj: float, wpk: float, wdi: float, wdj: float, wdk: float,
    c, mi11: float, mi12: float, mi21: float, mi22: float,
) -> tuple[float, float, float, float]:  # fmt: skip
    """ETDRK4's nonlinear remainder (eta_dd, eps_dd rows) and (w_Ae, w_Ad): the exact rigid-body
    accelerations (dynamics.accelerations_fast, same physics, eqs 4, 5, A.6) minus the frozen linear
    part M(eps_g)^-1 (K_t i - b q_dot). ``c`` is PLANT_CONST."""
    kt_az, kt_el, b_az, b_el, c_az, c_el, s_az, s_el, k_az, k_el, ph_az, ph_el = c[:12]
    ar, ae, ad, are, ard, ade, bn, be, bk, bne, bnk, bke = c[12:]
    ta = kt_az * i_az - b_az * eta_d
    te = kt_el * i_el - b_el * eps_d
    t_az = ta + k_az * math.cos(ph_az + eta)  # eq (15)
    t_el = te + k_el * math.cos(ph_el + eps)
    if c_az > 0.0:
        t_az -= c_az * math.tanh(eta_d / s_az)
    if c_el > 0.0:
        t_el -= c_el * math.tanh(eps_d / s_el)
    ch, sh = math.cos(eta), math.sin(eta)
    ce, se = math.cos(eps), math.sin(eps)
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
    m11 = bk - se * (-ar * se + ard * ce) + ce * (-ard * se + ad * ce)  # J_eq, (A.6)
    m12 = -are * se + ade * ce
    r1 = t_az - (tbk - se * tr + ce * td)
    r2 = t_el - tq
    det = m11 * ae - m12 * m12
    hdd = (r1 * ae - m12 * r2) / det
    edd = (m11 * r2 - m12 * r1) / det
    return hdd - (mi11 * ta + mi12 * te), edd - (mi21 * ta + mi22 * te), wae, wad


def etdrk4_substep(
    z0: float, z1: float, z2: float, z3: float, z4: float, z5: float, le: float, ld: float,
    t0: float, h: float, w0i: float, w0j: float, w0k: float, wdi: float, wdj: float, wdk: float,
    f_az: float, f_el: float, c, cf,
) -> tuple[float, float, float, float, float, float, float, float]:  # fmt: skip
    """One ETDRK4 substep of length h from t0 (seconds into the control step) of the state
    (eta, eps, eta_d, eps_d, i_az, i_el) and RK4 of the LOS angles (le, ld); base rate
    w0 + wd t; constant voltage forcing (f_az, f_el) = u / L_a. ``cf``: the coefficients of the grid
    point of z1 (GimbalPlant._flat_coeffs); ``c``: PLANT_CONST. Cox & Matthews (2002):
    z+ = E z + F1 N(z) + F2 (N(a) + N(b)) + F3 N(c)."""
    (
        a02, a03, a04, a05, a12, a13, a14, a15, a22, a23, a24, a25,
        a32, a33, a34, a35, a42, a43, a44, a45, a52, a53, a54, a55,
        e02, e03, e04, e05, e12, e13, e14, e15, e22, e23, e24, e25,
        e32, e33, e34, e35, e42, e43, e44, e45, e52, e53, e54, e55,
        p02, p03, p04, p05, p12, p13, p14, p15, p22, p23, p24, p25,
        p32, p33, p34, p35, p42, p43, p44, p45, p52, p53, p54, p55,
        f02, f03, f12, f13, f22, f23, f32, f33, f42, f43, f52, f53,
        h02, h03, h12, h13, h22, h23, h32, h33, h42, h43, h52, h53,
        k02, k03, k12, k13, k22, k23, k32, k33, k42, k43, k52, k53,
        q04, q05, q14, q15, q24, q25, q34, q35, q44, q45, q54, q55,
        mi11, mi12, mi21, mi22,
    ) = cf  # fmt: skip
    # E(h/2) (a), E(h) (e), (h/2) phi1(hL/2) (p), F1 (f), F2 (h), F3 (k), h phi1(hL) (q), M(eps_g)^-1.
    # Columns 0, 1 of E are exactly the unit vectors (L has zero columns for eta, eps), so those
    # products are left out.
    hh = 0.5 * h
    # base rate at t0, t0 + h/2, t0 + h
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
    nu0, nu1, nu2, nu3 = remainder(
        z0, z1, z2, z3, z4, z5, wi0, wj0, wk0, wdi, wdj, wdk, c, mi11, mi12, mi21, mi22
    )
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
    na0, na1, na2, na3 = remainder(
        s0, s1, s2, s3, s4, s5, wi1, wj1, wk1, wdi, wdj, wdk, c, mi11, mi12, mi21, mi22
    )
    b0 = ez0 + (p02 * na0 + p03 * na1) + u0
    b1 = ez1 + (p12 * na0 + p13 * na1) + u1
    b2 = ez2 + (p22 * na0 + p23 * na1) + u2
    b3 = ez3 + (p32 * na0 + p33 * na1) + u3
    b4 = ez4 + (p42 * na0 + p43 * na1) + u4
    b5 = ez5 + (p52 * na0 + p53 * na1) + u5
    nb0, nb1, nb2, nb3 = remainder(
        b0, b1, b2, b3, b4, b5, wi1, wj1, wk1, wdi, wdj, wdk, c, mi11, mi12, mi21, mi22
    )
    d0 = 2.0 * nb0 - nu0
    d1 = 2.0 * nb1 - nu1
    c0 = (s0 + a02 * s2 + a03 * s3 + a04 * s4 + a05 * s5) + (p02 * d0 + p03 * d1) + u0
    c1 = (s1 + a12 * s2 + a13 * s3 + a14 * s4 + a15 * s5) + (p12 * d0 + p13 * d1) + u1
    c2 = (a22 * s2 + a23 * s3 + a24 * s4 + a25 * s5) + (p22 * d0 + p23 * d1) + u2
    c3 = (a32 * s2 + a33 * s3 + a34 * s4 + a35 * s5) + (p32 * d0 + p33 * d1) + u3
    c4 = (a42 * s2 + a43 * s3 + a44 * s4 + a45 * s5) + (p42 * d0 + p43 * d1) + u4
    c5 = (a52 * s2 + a53 * s3 + a54 * s4 + a55 * s5) + (p52 * d0 + p53 * d1) + u5
    nc0, nc1, nc2, nc3 = remainder(
        c0, c1, c2, c3, c4, c5, wi2, wj2, wk2, wdi, wdj, wdk, c, mi11, mi12, mi21, mi22
    )
    d0 = na0 + nb0
    d1 = na1 + nb1
    n0 = (
        (z0 + e02 * z2 + e03 * z3 + e04 * z4 + e05 * z5)
        + (f02 * nu0 + f03 * nu1) + (h02 * d0 + h03 * d1) + (k02 * nc0 + k03 * nc1)
        + q04 * f_az + q05 * f_el
    )  # fmt: skip
    n1 = (
        (z1 + e12 * z2 + e13 * z3 + e14 * z4 + e15 * z5)
        + (f12 * nu0 + f13 * nu1) + (h12 * d0 + h13 * d1) + (k12 * nc0 + k13 * nc1)
        + q14 * f_az + q15 * f_el
    )  # fmt: skip
    n2 = (
        (e22 * z2 + e23 * z3 + e24 * z4 + e25 * z5)
        + (f22 * nu0 + f23 * nu1) + (h22 * d0 + h23 * d1) + (k22 * nc0 + k23 * nc1)
        + q24 * f_az + q25 * f_el
    )  # fmt: skip
    n3 = (
        (e32 * z2 + e33 * z3 + e34 * z4 + e35 * z5)
        + (f32 * nu0 + f33 * nu1) + (h32 * d0 + h33 * d1) + (k32 * nc0 + k33 * nc1)
        + q34 * f_az + q35 * f_el
    )  # fmt: skip
    n4 = (
        (e42 * z2 + e43 * z3 + e44 * z4 + e45 * z5)
        + (f42 * nu0 + f43 * nu1) + (h42 * d0 + h43 * d1) + (k42 * nc0 + k43 * nc1)
        + q44 * f_az + q45 * f_el
    )  # fmt: skip
    n5 = (
        (e52 * z2 + e53 * z3 + e54 * z4 + e55 * z5)
        + (f52 * nu0 + f53 * nu1) + (h52 * d0 + h53 * d1) + (k52 * nc0 + k53 * nc1)
        + q54 * f_az + q55 * f_el
    )  # fmt: skip
    le += h / 6.0 * (nu2 + 2.0 * (na2 + nb2) + nc2)
    ld += h / 6.0 * (nu3 + 2.0 * (na3 + nb3) + nc3)
    return n0, n1, n2, n3, n4, n5, le, ld


def outputs(
    eta: float, eps: float, eta_d: float, eps_d: float, i_az: float, i_el: float, los_e: float, los_d: float,
    wpi: float, wpj: float, wpk: float, dpi: float, dpj: float, dpk: float,
    k_el: float, theta_m: float, k_az: float, psi_m: float, c, cg_el: float, cg_az: float, a, b,
) -> tuple[float, ...]:  # fmt: skip
    """The plant outputs of one instant (GimbalPlant.outputs, PlantOutputs' order with omega_A and
    omega_B spread out): eta, eps, eta_d, eps_d, w_Ar, w_Ae, w_Ad, w_Bn, w_Be, w_Bk, i_az, i_el,
    T_m-az, T_m-el, dynamic disturbance az (A.5), el (B.4/B.5), static az, el (eq 15), los_e, los_d.
    ``c``: PLANT_CONST (motor and friction constants used); a, b: flat inertias."""
    kt_az, kt_el, b_az, b_el, c_az, c_el, s_az, s_el = c[:8]
    tm_az = kt_az * i_az
    tm_el = kt_el * i_el
    ts_el = k_el * math.cos(theta_m + eps + cg_el)  # eq (15)
    ts_az = k_az * math.cos(psi_m + eta + cg_az)
    t_az = tm_az + ts_az + friction(b_az, c_az, s_az, eta_d)
    t_el = tm_el + ts_el + friction(b_el, c_el, s_el, eps_d)
    hdd, edd, war, wae, wad, wbn, wbe = accelerations_fast(
        a, b, eta, eps, eta_d, eps_d, wpi, wpj, wpk, dpi, dpj, dpk, t_az, t_el
    )
    se, ce = math.sin(eps), math.cos(eps)
    j_eq = b[2] + a[0] * se * se + a[2] * ce * ce - a[4] * math.sin(2.0 * eps)  # (A.6)
    wbk = wpk + eta_d
    dw_bk = dpk + hdd  # (4c)
    ch, sh = math.cos(eta), math.sin(eta)
    dw_ae = -sh * dpi + ch * dpj - wbn * eta_d + edd  # (5b) differentiated
    return (
        eta, eps, eta_d, eps_d, war, wae, wad, wbn, wbe, wbk, i_az, i_el, tm_az, tm_el,
        j_eq * dw_bk - t_az,  # T_d of (A.5)
        a[1] * dw_ae - t_el,  # T_D-EL of (B.4)/(B.5)
        ts_az, ts_el, los_e, los_d,
    )  # fmt: skip
