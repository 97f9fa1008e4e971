"""The torques on the joints: friction, the static unbalance of eq (15), the cable restraint, the
external disturbance torques and the step's torque row, and their sum with the motors' and the
stops'."""

from __future__ import annotations

import math

from gimbal_plant.kernels.faults import clamp_torque
from gimbal_plant.kernels.layout import (
    P_B_AZ,
    P_B_EL,
    P_C_AZ,
    P_C_EL,
    P_CABLE_C_AZ,
    P_CABLE_C_EL,
    P_CABLE_K_AZ,
    P_CABLE_K_EL,
    P_CABLE_Q0_AZ,
    P_CABLE_Q0_EL,
    P_FLEX_AZ,
    P_FLEX_EL,
    P_KT_AZ,
    P_KT_EL,
    P_S_AZ,
    P_S_EL,
    P_STOP_C_AZ,
    P_STOP_C_EL,
    P_STOP_K_AZ,
    P_STOP_K_EL,
    P_TRAVEL_AZ,
    P_TRAVEL_EL,
    U_CLAMP_AZ,
    U_CLAMP_EL,
    U_HOLD_AZ,
    U_HOLD_EL,
    U_K_AZ,
    U_K_EL,
    U_PH_AZ,
    U_PH_EL,
    U_TX_AZ,
    U_TX_EL,
)
from gimbal_plant.kernels.limits import stop_torque


def friction(viscous: float, coulomb: float, smoothing_rate: float, q_dot: float) -> float:
    """Viscous plus smoothed Coulomb friction torque on the joint, N m (motor.friction_torque)."""
    t = -viscous * q_dot
    if coulomb > 0.0:
        t -= coulomb * math.tanh(q_dot / smoothing_rate)
    return t


def cable_torque(stiffness: float, damping: float, neutral: float, q: float, q_dot: float) -> float:
    """The cable restraint's torque on a joint at angle q, N m: a linear spring about the neutral
    angle and a viscous damper, -(k (q - q0) + c q_dot) (docs/model.md#cable-restraint)."""
    return -(stiffness * (q - neutral) + damping * q_dot)


def unbalance_terms(
    m_el: float, r_el: float, cg_el: float, m_az: float, r_az: float, cg_az: float,
    a_v: float, theta_m: float, a_h: float, psi_m: float,
) -> tuple[float, float, float, float]:  # fmt: skip
    """eq (15)'s terms (U_*) from the plane components of the base acceleration
    (unbalance.plane_components): k_el = m_EL a_v R_EL, ph_el = theta_m + theta_EL, likewise azimuth."""
    return m_el * a_v * r_el, theta_m + cg_el, m_az * a_h * r_az, psi_m + cg_az


def unbalance_row(unb) -> tuple[float, float, float, float, float, float, float, float, float, float]:
    """The torque row unb (U_*, N_TORQUE_ROW wide) as a tuple (the compiled loop passes tuples, not
    array views, to the per-substep kernels)."""
    return unb[0], unb[1], unb[2], unb[3], unb[4], unb[5], unb[6], unb[7], unb[8], unb[9]


def torque_row(unb, clamp) -> tuple[float, float, float, float, float, float, float, float, float, float]:
    """The step's torque row: the held inputs unb (N_UNBALANCE: eq (15), disturbance torques) and the
    clamp (stuck_clamp's (on_az, angle_az, on_el, angle_el))."""
    return (
        unb[U_K_EL], unb[U_PH_EL], unb[U_K_AZ], unb[U_PH_AZ], unb[U_TX_AZ], unb[U_TX_EL],
        clamp[0], clamp[1], clamp[2], clamp[3],
    )  # fmt: skip


def static_unbalance(k: float, phase: float, q: float) -> float:
    """eq (15): the static-unbalance torque k cos(phase + q) about a joint at angle q, N m."""
    return k * math.cos(phase + q)


def joint_torques(
    par, unb, eta: float, eps: float, eta_d: float, eps_d: float, i_az: float, i_el: float
) -> tuple[float, float, float, float, float, float]:
    """Net torques on the joints (t_az about k, t_el about e) and their motor (tm) and static
    unbalance (ts) parts: (t_az, t_el, tm_az, tm_el, ts_az, ts_el), N m. The net torques include
    friction, the external disturbance torques (unb[U_TX_*]), past a travel limit the hard stop's
    torque (stop_torque), the cable restraint (cable_torque, where its stiffness or damping is not
    zero) and a stuck rotor's clamp (clamp_torque, while unb's U_CLAMP_* is on). Each
    is added only when non-zero or on, so a run without them computes the very same floats as
    before they existed. unb: the torque row (U_*)."""
    tm_az = par[P_KT_AZ] * i_az
    tm_el = par[P_KT_EL] * i_el
    ts_az = static_unbalance(unb[U_K_AZ], unb[U_PH_AZ], eta)
    ts_el = static_unbalance(unb[U_K_EL], unb[U_PH_EL], eps)
    t_az = tm_az + ts_az + friction(par[P_B_AZ], par[P_C_AZ], par[P_S_AZ], eta_d)
    t_el = tm_el + ts_el + friction(par[P_B_EL], par[P_C_EL], par[P_S_EL], eps_d)
    t_az, t_el = joint_loads(par, unb, t_az, t_el, eta, eps, eta_d, eps_d)
    return t_az, t_el, tm_az, tm_el, ts_az, ts_el


def joint_loads(
    par, unb, t_az: float, t_el: float, eta: float, eps: float, eta_d: float, eps_d: float
) -> tuple[float, float]:
    """The torques t_az, t_el on the joints with the loads of the joints themselves added: the
    external disturbance torques (unb[U_TX_*]), past a travel limit the hard stop's torque
    (stop_torque) and the cable restraint (cable_torque, where its stiffness or damping is not zero),
    each only when non-zero, and a stuck rotor's clamp on the joint (clamp_torque, while unb's
    U_CLAMP_* is on and the axis has no structural mode). joint_torques' and the two-inertia plant's
    (structure.py) one copy."""
    tx_az, tx_el = unb[U_TX_AZ], unb[U_TX_EL]
    if tx_az != 0.0:
        t_az += tx_az
    if tx_el != 0.0:
        t_el += tx_el
    s_az = stop_torque(par[P_TRAVEL_AZ], par[P_STOP_K_AZ], par[P_STOP_C_AZ], eta, eta_d)
    if s_az != 0.0:
        t_az += s_az
    s_el = stop_torque(par[P_TRAVEL_EL], par[P_STOP_K_EL], par[P_STOP_C_EL], eps, eps_d)
    if s_el != 0.0:
        t_el += s_el
    if par[P_CABLE_K_AZ] != 0.0 or par[P_CABLE_C_AZ] != 0.0:
        t_az += cable_torque(par[P_CABLE_K_AZ], par[P_CABLE_C_AZ], par[P_CABLE_Q0_AZ], eta, eta_d)
    if par[P_CABLE_K_EL] != 0.0 or par[P_CABLE_C_EL] != 0.0:
        t_el += cable_torque(par[P_CABLE_K_EL], par[P_CABLE_C_EL], par[P_CABLE_Q0_EL], eps, eps_d)
    # a stuck rotor (added only while stuck, as the stops) holds the joint where the axis has no
    # structural mode (with it, the rotor: structure.rotor_torques)
    if unb[U_CLAMP_AZ] != 0.0 and par[P_FLEX_AZ] == 0.0:
        t_az += clamp_torque(par[P_STOP_K_AZ], par[P_STOP_C_AZ], unb[U_HOLD_AZ], eta, eta_d)
    if unb[U_CLAMP_EL] != 0.0 and par[P_FLEX_EL] == 0.0:
        t_el += clamp_torque(par[P_STOP_K_EL], par[P_STOP_C_EL], unb[U_HOLD_EL], eps, eps_d)
    return t_az, t_el
