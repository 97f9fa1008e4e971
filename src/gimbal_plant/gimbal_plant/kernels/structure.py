"""The two-inertia plant: an axis whose structural mode is on has its motor's rotor (inertia J_m) as a
body of its own, coupled to the payload (the gimbal it turns) by a torsional shaft of stiffness k and
damping c (docs/model.md#structural-mode). Per flexible axis, with r the rotor's angle relative to its
carrier (azimuth: the base P, about k; elevation: the outer gimbal B, about e) and q the joint
(eta, eps):

  J_m (w_c_dot + r_dd) = K_t i + f(r_d) - T_sh            rotor, w_c the carrier's inertial rate
  T_sh = k (r - q) + c (r_d - q_d)                         the shaft's torque on the payload
  L_a di/dt = u - R_a i - K_e r_d                          the armature sees the rotor's rate

and the payload is the rigid body of gimbal_plant.dynamics (its inertias without that rotor) under
T_sh, the static unbalance (eq 15), the joint's own loads (disturbance, stops, cable) and, about k,
the elevation rotor's reaction -J_m,el (w_Be + r_d,el) w_Bn (its angular momentum about e turned by
B's rate about n). w_c_dot: azimuth dw_pk/dt; elevation dw_Be/dt = -sin(eta) dw_pi + cos(eta) dw_pj -
w_Bn eta_d (eq 4b differentiated). An axis without its mode is as in the rigid plant (motor torque and
friction on the joint, back-EMF of the joint rate). Integrated by classical RK4 over the whole state
(``flex_substep``): the mode and the armature pole are explicit, so GimbalPlant refuses a substep too
long for them (gimbal_plant.plant.check_stop_stability).
"""

from __future__ import annotations

import math

from gimbal_plant.kernels.faults import clamp_torque
from gimbal_plant.kernels.layout import (
    P_B_AZ,
    P_B_EL,
    P_C_AZ,
    P_C_EL,
    P_C_SH_AZ,
    P_C_SH_EL,
    P_FLEX_AZ,
    P_FLEX_EL,
    P_JM_AZ,
    P_JM_EL,
    P_K_SH_AZ,
    P_K_SH_EL,
    P_KE_AZ,
    P_KE_EL,
    P_KT_AZ,
    P_KT_EL,
    P_L_AZ,
    P_L_EL,
    P_R_AZ,
    P_R_EL,
    P_S_AZ,
    P_S_EL,
    P_STOP_C_AZ,
    P_STOP_C_EL,
    P_STOP_K_AZ,
    P_STOP_K_EL,
    U_CLAMP_AZ,
    U_CLAMP_EL,
    U_HOLD_AZ,
    U_HOLD_EL,
    U_K_AZ,
    U_K_EL,
    U_PH_AZ,
    U_PH_EL,
)
from gimbal_plant.kernels.rigid_body import accelerations_fast
from gimbal_plant.kernels.torques import friction, joint_loads, static_unbalance


def shaft_torque(stiffness: float, damping: float, r: float, q: float, r_d: float, q_d: float) -> float:
    """The shaft's torque on the payload, N m: k (r - q) + c (r_d - q_d) (minus it on the rotor)."""
    return stiffness * (r - q) + damping * (r_d - q_d)


def rotor_torques(
    flex: float, k_sh: float, c_sh: float, viscous: float, coulomb: float, smoothing_rate: float,
    stop_k: float, stop_c: float, clamp: float, hold: float, tm: float, ts: float,
    r: float, q: float, r_d: float, q_d: float,
) -> tuple[float, float, float]:  # fmt: skip
    """One axis's torques before the joint's own loads: (on the payload's joint, on the rotor, the
    shaft's), N m. With its mode on (flex) the shaft carries the rotor's motor torque tm and friction
    to the payload, and a stuck rotor's clamp (clamp on, at hold) holds the rotor; without it, the
    motor torque and friction act on the joint (the rotor torque 0, the shaft's the motor torque).
    ts: the joint's static unbalance (eq 15)."""
    if flex != 0.0:
        sh = shaft_torque(k_sh, c_sh, r, q, r_d, q_d)
        rot = tm + friction(viscous, coulomb, smoothing_rate, r_d) - sh
        if clamp != 0.0:
            rot += clamp_torque(stop_k, stop_c, hold, r, r_d)
        return sh + ts, rot, sh
    return tm + ts + friction(viscous, coulomb, smoothing_rate, q_d), 0.0, tm


def flex_torques(par, unb, z, wbn: float, wbe: float):
    """The torques of the state z (X_*) with B's rates (w_Bn, w_Be): (t_az, t_el) on the payload's
    joints (net, with the elevation rotor's reaction about k), (rot_az, rot_el) on the rotors (0 on an
    axis without its mode), the motor torques, the static unbalance and the shaft torques (the motor
    torque on an axis without its mode): (t_az, t_el, rot_az, rot_el, tm_az, tm_el, ts_az, ts_el,
    sh_az, sh_el), N m. A stuck rotor's clamp holds the rotor where the axis has its mode, the joint
    where it has not (joint_loads)."""
    eta, eps, eta_d, eps_d, i_az, i_el = z[0], z[1], z[2], z[3], z[4], z[5]
    r_az, r_el, r_az_d, r_el_d = z[8], z[9], z[10], z[11]
    tm_az = par[P_KT_AZ] * i_az
    tm_el = par[P_KT_EL] * i_el
    ts_az = static_unbalance(unb[U_K_AZ], unb[U_PH_AZ], eta)
    ts_el = static_unbalance(unb[U_K_EL], unb[U_PH_EL], eps)
    t_az, rot_az, sh_az = rotor_torques(
        par[P_FLEX_AZ], par[P_K_SH_AZ], par[P_C_SH_AZ], par[P_B_AZ], par[P_C_AZ], par[P_S_AZ],
        par[P_STOP_K_AZ], par[P_STOP_C_AZ], unb[U_CLAMP_AZ], unb[U_HOLD_AZ], tm_az, ts_az,
        r_az, eta, r_az_d, eta_d,
    )  # fmt: skip
    t_el, rot_el, sh_el = rotor_torques(
        par[P_FLEX_EL], par[P_K_SH_EL], par[P_C_SH_EL], par[P_B_EL], par[P_C_EL], par[P_S_EL],
        par[P_STOP_K_EL], par[P_STOP_C_EL], unb[U_CLAMP_EL], unb[U_HOLD_EL], tm_el, ts_el,
        r_el, eps, r_el_d, eps_d,
    )  # fmt: skip
    if par[P_FLEX_EL] != 0.0:
        t_az -= par[P_JM_EL] * (wbe + r_el_d) * wbn  # the elevation rotor's reaction about k
    t_az, t_el = joint_loads(par, unb, t_az, t_el, eta, eps, eta_d, eps_d)
    return t_az, t_el, rot_az, rot_el, tm_az, tm_el, ts_az, ts_el, sh_az, sh_el


def flex_derivative(
    par, a, b, unb, z, wpi: float, wpj: float, wpk: float, dpi: float, dpj: float, dpk: float,
    u_az: float, u_el: float,
):  # fmt: skip
    """dz/dt of the two-inertia plant's state z (X_*) at base rate w_p, its derivative dw_p and the
    applied voltages (u_az, u_el); a rotor without its mode keeps its (unused) state."""
    eta, eps, eta_d, eps_d, i_az, i_el = z[0], z[1], z[2], z[3], z[4], z[5]
    r_az_d, r_el_d = z[10], z[11]
    ch, sh = math.cos(eta), math.sin(eta)
    wbn = ch * wpi + sh * wpj  # eq (4a), (4b)
    wbe = -sh * wpi + ch * wpj
    t_az, t_el, rot_az, rot_el, _, _, _, _, _, _ = flex_torques(par, unb, z, wbn, wbe)
    hdd, edd, _, wae, wad, _, _ = accelerations_fast(
        a, b, eta, eps, eta_d, eps_d, wpi, wpj, wpk, dpi, dpj, dpk, t_az, t_el
    )
    if par[P_FLEX_AZ] != 0.0:
        m_az, vr_az, ar_az = r_az_d, r_az_d, rot_az / par[P_JM_AZ] - dpk
    else:
        m_az, vr_az, ar_az = eta_d, 0.0, 0.0
    if par[P_FLEX_EL] != 0.0:
        m_el, vr_el = r_el_d, r_el_d
        ar_el = rot_el / par[P_JM_EL] - (-sh * dpi + ch * dpj - wbn * eta_d)
    else:
        m_el, vr_el, ar_el = eps_d, 0.0, 0.0
    di_az = (u_az - par[P_R_AZ] * i_az - par[P_KE_AZ] * m_az) / par[P_L_AZ]
    di_el = (u_el - par[P_R_EL] * i_el - par[P_KE_EL] * m_el) / par[P_L_EL]
    return eta_d, eps_d, hdd, edd, di_az, di_el, wae, wad, vr_az, vr_el, ar_az, ar_el


def _axpy(z, c: float, d):
    """z + c d, element by element (12 floats)."""
    return (
        z[0] + c * d[0], z[1] + c * d[1], z[2] + c * d[2], z[3] + c * d[3], z[4] + c * d[4],
        z[5] + c * d[5], z[6] + c * d[6], z[7] + c * d[7], z[8] + c * d[8], z[9] + c * d[9],
        z[10] + c * d[10], z[11] + c * d[11],
    )  # fmt: skip


def _add(x, y):
    """x + y, element by element (12 floats)."""
    return (
        x[0] + y[0], x[1] + y[1], x[2] + y[2], x[3] + y[3], x[4] + y[4], x[5] + y[5],
        x[6] + y[6], x[7] + y[7], x[8] + y[8], x[9] + y[9], x[10] + y[10], x[11] + y[11],
    )  # fmt: skip


def _rk4_sum(z, c: float, k1, k2, k3, k4):
    """z + c (k1 + 2 (k2 + k3) + k4), element by element (12 floats)."""
    return _axpy(z, c, _add(_axpy(k1, 2.0, _add(k2, k3)), k4))


def flex_substep(
    z, t0: float, h: float, w0i: float, w0j: float, w0k: float, wdi: float, wdj: float, wdk: float,
    u_az: float, u_el: float, par, a, b, unb,
):  # fmt: skip
    """One classical RK4 substep of length h from t0 (seconds into the control step) of the
    two-inertia plant's state z (X_*, 12 floats): base rate w0 + wd t, applied voltages held."""
    hh = 0.5 * h
    t1, t2 = t0 + hh, t0 + h
    k1 = flex_derivative(
        par, a, b, unb, z, w0i + wdi * t0, w0j + wdj * t0, w0k + wdk * t0, wdi, wdj, wdk, u_az, u_el
    )
    wi1, wj1, wk1 = w0i + wdi * t1, w0j + wdj * t1, w0k + wdk * t1
    k2 = flex_derivative(par, a, b, unb, _axpy(z, hh, k1), wi1, wj1, wk1, wdi, wdj, wdk, u_az, u_el)
    k3 = flex_derivative(par, a, b, unb, _axpy(z, hh, k2), wi1, wj1, wk1, wdi, wdj, wdk, u_az, u_el)
    k4 = flex_derivative(
        par, a, b, unb, _axpy(z, h, k3), w0i + wdi * t2, w0j + wdj * t2, w0k + wdk * t2, wdi, wdj, wdk,
        u_az, u_el,
    )  # fmt: skip
    return _rk4_sum(z, h / 6.0, k1, k2, k3, k4)
