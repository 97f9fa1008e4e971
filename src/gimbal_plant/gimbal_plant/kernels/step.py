"""The plant's control step (the substeps of one period with the drive's applied voltages) and its
outputs at an instant."""

from __future__ import annotations

import math

from gimbal_plant.kernels.etdrk4 import etdrk4_substep
from gimbal_plant.kernels.layout import (
    P_FLEX_AZ,
    P_FLEX_EL,
    P_ILIM_AZ,
    P_ILIM_EL,
    P_KE_AZ,
    P_KE_EL,
    P_L_AZ,
    P_L_EL,
    P_R_AZ,
    P_R_EL,
    P_SUBSTEPS,
    P_VLIM_AZ,
    P_VLIM_EL,
    flexible,
    grid_index,
    inertias,
    motor_rates,
    substep_length,
)
from gimbal_plant.kernels.limits import clip_voltage
from gimbal_plant.kernels.rigid_body import accelerations_fast, mass_matrix_terms
from gimbal_plant.kernels.structure import flex_substep, flex_torques
from gimbal_plant.kernels.torques import joint_torques, unbalance_row


def base_rate_slope(
    w0i: float, w0j: float, w0k: float, w1i: float, w1j: float, w1k: float, dt: float
) -> tuple[float, float, float]:
    """The base rate's slope within a step: the secant from the sample of t_k to that of t_k+1, so the
    base rate is continuous across steps (GimbalPlant.step, docs/model.md)."""
    return (w1i - w0i) / dt, (w1j - w0j) / dt, (w1k - w0k) / dt


def plant_step(
    par, x, v_az: float, v_el: float, w0i: float, w0j: float, w0k: float,
    wdi: float, wdj: float, wdk: float, unb, dt: float, table, have,
):  # fmt: skip
    """One control step of dt with ZOH voltage commands (v_az, v_el) from the state x (X_*): the drive's
    voltage clip and current foldback, forcing u / L_a, then P_SUBSTEPS ETDRK4 substeps with the base
    rate w0 + wd t and the torque inputs unb (U_*: eq (15) terms, external torques) held.

    Returns (g, u_az, u_el, state): g = -1 and the new state, or the grid point g whose coefficients
    the caller must put in table[g] (and set have[g]) before calling again, with x unchanged. The
    applied voltages (u_az, u_el) come either way. With a structural mode on (layout.flexible), the
    two-inertia plant's RK4 substeps (structure.flex_substep) instead, which need no coefficients.
    """
    eta, eps, eta_d, eps_d, i_az, i_el, le, ld = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
    r_az, r_el, r_az_d, r_el_d = x[8], x[9], x[10], x[11]
    m_az, m_el = motor_rates(par, x)
    u_az = clip_voltage(v_az, par[P_VLIM_AZ], par[P_ILIM_AZ], par[P_R_AZ], par[P_KE_AZ], m_az)
    u_el = clip_voltage(v_el, par[P_VLIM_EL], par[P_ILIM_EL], par[P_R_EL], par[P_KE_EL], m_el)
    h = substep_length(par, dt)
    a, b = inertias(par)
    u = unbalance_row(unb)
    if flexible(par):
        z = (eta, eps, eta_d, eps_d, i_az, i_el, le, ld, r_az, r_el, r_az_d, r_el_d)
        for j in range(int(par[P_SUBSTEPS])):
            z = flex_substep(z, j * h, h, w0i, w0j, w0k, wdi, wdj, wdk, u_az, u_el, par, a, b, u)
        return -1, u_az, u_el, z
    f_az = u_az / par[P_L_AZ]
    f_el = u_el / par[P_L_EL]
    z0, z1, z2, z3, z4, z5, zl, zd = eta, eps, eta_d, eps_d, i_az, i_el, le, ld
    for j in range(int(par[P_SUBSTEPS])):
        g = grid_index(z1)
        if not have[g]:
            return g, u_az, u_el, (eta, eps, eta_d, eps_d, i_az, i_el, le, ld, r_az, r_el, r_az_d, r_el_d)
        z0, z1, z2, z3, z4, z5, zl, zd = etdrk4_substep(
            z0, z1, z2, z3, z4, z5, zl, zd, j * h, h, w0i, w0j, w0k, wdi, wdj, wdk, f_az, f_el, par, a, b,
            u, table[g],
        )  # fmt: skip
    return -1, u_az, u_el, (z0, z1, z2, z3, z4, z5, zl, zd, r_az, r_el, r_az_d, r_el_d)


def plant_outputs(
    par, x, wpi: float, wpj: float, wpk: float, dpi: float, dpj: float, dpk: float, unb
) -> tuple[float, ...]:
    """The plant outputs (O_*) of state x and the base sample (rate w_p, its derivative dw_p) of the
    same instant, with the torque inputs unb (U_*) of the step."""
    eta, eps, eta_d, eps_d, i_az, i_el, los_e, los_d = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
    a, b = inertias(par)
    if flexible(par):
        return flex_outputs(par, a, b, x, wpi, wpj, wpk, dpi, dpj, dpk, unbalance_row(unb))
    t_az, t_el, tm_az, tm_el, ts_az, ts_el = joint_torques(
        par, unbalance_row(unb), eta, eps, eta_d, eps_d, i_az, i_el
    )
    hdd, edd, war, wae, wad, wbn, wbe = accelerations_fast(
        a, b, eta, eps, eta_d, eps_d, wpi, wpj, wpk, dpi, dpj, dpk, t_az, t_el
    )
    j_eq, _, _ = mass_matrix_terms(a, b, math.sin(eps), math.cos(eps))  # (A.6)
    wbk = wpk + eta_d
    dw_bk = dpk + hdd  # (4c)
    ch, sh = math.cos(eta), math.sin(eta)
    dw_ae = -sh * dpi + ch * dpj - wbn * eta_d + edd  # (5b) differentiated
    return (
        eta, eps, eta_d, eps_d, war, wae, wad, wbn, wbe, wbk, i_az, i_el, tm_az, tm_el,
        j_eq * dw_bk - t_az,  # T_d of (A.5)
        a[1] * dw_ae - t_el,  # T_D-EL of (B.4)/(B.5)
        ts_az, ts_el, los_e, los_d, eta, eps, eta_d, eps_d, tm_az, tm_el,
    )  # fmt: skip


def flex_outputs(
    par, a, b, x, wpi: float, wpj: float, wpk: float, dpi: float, dpj: float, dpk: float, unb
) -> tuple[float, ...]:
    """plant_outputs of the two-inertia plant (structure.py): the payload's joints and rates, the
    dynamic disturbance on the payload (its inertias, its net torques) and the motor side (O_R_*,
    O_TSH_*)."""
    eta, eps, eta_d, eps_d, i_az, i_el, los_e, los_d = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
    z = (eta, eps, eta_d, eps_d, i_az, i_el, los_e, los_d, x[8], x[9], x[10], x[11])
    ch, sh = math.cos(eta), math.sin(eta)
    t_az, t_el, _, _, tm_az, tm_el, ts_az, ts_el, sh_az, sh_el = flex_torques(
        par, unb, z, ch * wpi + sh * wpj, -sh * wpi + ch * wpj
    )
    hdd, edd, war, wae, wad, wbn, wbe = accelerations_fast(
        a, b, eta, eps, eta_d, eps_d, wpi, wpj, wpk, dpi, dpj, dpk, t_az, t_el
    )
    j_eq, _, _ = mass_matrix_terms(a, b, math.sin(eps), math.cos(eps))  # (A.6), of the payload
    dw_ae = -sh * dpi + ch * dpj - wbn * eta_d + edd  # (5b) differentiated
    ra, ra_d = (x[8], x[10]) if par[P_FLEX_AZ] != 0.0 else (eta, eta_d)
    re, re_d = (x[9], x[11]) if par[P_FLEX_EL] != 0.0 else (eps, eps_d)
    return (
        eta, eps, eta_d, eps_d, war, wae, wad, wbn, wbe, wpk + eta_d, i_az, i_el, tm_az, tm_el,
        j_eq * (dpk + hdd) - t_az, a[1] * dw_ae - t_el, ts_az, ts_el, los_e, los_d,
        ra, re, ra_d, re_d, sh_az, sh_el,
    )  # fmt: skip
