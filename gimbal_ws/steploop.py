"""The engine's step loop: the one copy of the lockstep step order over the component kernels.

``run_steps`` advances steps k0..k1-1 of a run in the graph's order (docs/architecture.md):
the plant's outputs of step k, the gyro's initial output (k = 0), per controller the pick-off
reading and the controller step, then the gyro advanced with step k's true rate, and the plant
integrated over [t_k, t_k+1] with step k's voltages. Each of these is a kernel of the component
packages (gimbal_plant.kernels, gimbal_sensors.kernels, gimbal_control.kernels), the very functions
the core classes, and so the nodes, call. The plant's integration of step k is done at the top of
iteration k+1, so a call that must stop (a grid point's coefficients missing) stops before anything
of a step has happened and resumes there.

The same function runs interpreted (gimbal_ws.engine passes Python lists and tuples: plain floats
are what CPython computes fastest) or compiled by numba (gimbal_ws.jit; the engine passes numpy
arrays of the same layouts, and the plant's and gyro's parameters as tuples). Rules: only kernels,
indexing and arithmetic; no objects, no raising.

The per-step record ``rec[k]`` (REC_* columns): the plant outputs (gimbal_plant.kernels.O_*), then
the gyro measurement and the voltages the controllers command.
"""

from __future__ import annotations

from gimbal_common.faults import F_LOSS_AZ, F_LOSS_EL, F_OPEN_AZ, F_OPEN_EL, F_PICKOFF_FAIL
from gimbal_control.kernels import C_AZ, C_EL, CH_SERVED, N_CONTROLLER_STATE, controller_step, outer_axis_rate
from gimbal_plant.kernels import (
    N_OUTPUTS,
    N_STATE,
    O_EPS,
    O_EPS_D,
    O_ETA_D,
    O_LOS_D,
    O_LOS_E,
    O_W_AD,
    O_W_AE,
    O_W_AR,
    P_KE_AZ,
    P_KE_EL,
    X_EPS_D,
    X_ETA_D,
    base_rate_slope,
    faulty_voltage,
    plant_outputs,
    plant_step,
)
from gimbal_sensors.kernels import (
    N_GYRO_STATE,
    faulty_gyro_output,
    gyro_init,
    gyro_step,
    pickoff_draws,
    pickoff_measure,
)

REC_GYRO = N_OUTPUTS  # 3 columns: measured rate (r, e, d)
REC_V_AZ, REC_V_EL = N_OUTPUTS + 3, N_OUTPUTS + 4  # commanded armature voltages
N_REC = N_OUTPUTS + 5

DONE, NEED_COEFFICIENTS, NOT_FINITE = 0, 1, 2  # run_steps' status


def _store(dst, d0, src, n) -> None:
    """dst[d0 : d0 + n] = src[0:n] element by element (compiled, a tuple assigned to an array slice
    goes through a generic sequence copy, ~30 ns more per call here)."""
    for i in range(n):
        dst[d0 + i] = src[i]


def run_steps(
    k0, k1, dt, base_w, base_wd, unb, rate_cmd, angle_cmd,
    plant_par, x, table, have,
    gyro_par, gyro_st, y, gyro_noise, gyro_ptr,
    pick_par, pick_noise, ctl_par, ctl_st, rec, fault,
):  # fmt: skip
    """Steps k0..k1-1 in place; returns (k, status, info, value) with k the step it stopped at.

    Inputs per step k: base_w[k] (base rate, rows 0..n), base_wd[k] (its derivative), unb[k] (eq (15)
    terms, gimbal_plant.kernels.U_*), rate_cmd[k] and angle_cmd[k] (elevation, azimuth; NaN where the
    run has none). Parameters and state per component: plant_par, x (plant state), table and have
    (ETDRK4 coefficients per grid point); gyro_par, gyro_st, y (the gyro output of step k), the run's
    gyro draws and the index of the next one (gyro_ptr[0]); per controller c: pick_par[c],
    pick_noise[c] (its pick-off's draws), ctl_par[c], ctl_st[c]; fault[k] the fault row of step k
    (gimbal_common.faults F_*, n + 1 rows: the gyro's sample k+1 reads row k+1). Output: rec[k] (REC_*).

    status DONE; NEED_COEFFICIENTS (info: the grid point whose table row must be filled before
    calling again from k); NOT_FINITE (info: controller_step's status, value: the input's value).
    """
    for k in range(k0, k1):
        if k > 0:  # the plant integrates step k-1 with its voltages
            j = k - 1
            prev, w0, w1, fj = rec[j], base_w[j], base_w[k], fault[j]
            wdi, wdj, wdk = base_rate_slope(w0[0], w0[1], w0[2], w1[0], w1[1], w1[2], dt)
            ke_az, ke_el = plant_par[P_KE_AZ], plant_par[P_KE_EL]
            v_az = faulty_voltage(prev[REC_V_AZ], fj[F_LOSS_AZ], fj[F_OPEN_AZ], ke_az, x[X_ETA_D])
            v_el = faulty_voltage(prev[REC_V_EL], fj[F_LOSS_EL], fj[F_OPEN_EL], ke_el, x[X_EPS_D])
            g, _, _, xn = plant_step(
                plant_par, x, v_az, v_el, w0[0], w0[1], w0[2], wdi, wdj, wdk, unb[j], dt, table, have,
            )  # fmt: skip
            if g >= 0:
                return k, NEED_COEFFICIENTS, g, 0.0
            _store(x, 0, xn, N_STATE)
        w, wd = base_w[k], base_wd[k]
        o = plant_outputs(plant_par, x, w[0], w[1], w[2], wd[0], wd[1], wd[2], unb[k])
        w_ar, w_ae, w_ad = o[O_W_AR], o[O_W_AE], o[O_W_AD]
        if k == 0:
            gs, y0, p = gyro_init(gyro_par, w_ar, w_ae, w_ad, gyro_noise, gyro_ptr[0])
            _store(gyro_st, 0, gs, N_GYRO_STATE)
            _store(y, 0, faulty_gyro_output(fault[0], y0[0], y0[1], y0[2], y0[0], y0[1], y0[2]), 3)
            gyro_ptr[0] = p
        # the controllers, each with its pick-off, on what the plant published for step k
        w_bk = outer_axis_rate(o[O_EPS], w_ar, w_ad)
        rc, ac = rate_cmd[k], angle_cmd[k]
        v_az = v_el = 0.0
        for c in range(len(ctl_par)):
            pp = pick_par[c]
            p_az, p_el, _ = pickoff_measure(
                pp, o[O_ETA_D], o[O_EPS_D], w_bk, w_ae, pick_noise[c], k * pickoff_draws(pp)
            )
            if fault[k][F_PICKOFF_FAIL] != 0.0:
                p_az = p_el = 0.0
            cp, cs = ctl_par[c], ctl_st[c]
            code, bad, c_az, c_el, st = controller_step(
                cp, cs, rc[0], rc[1], ac[0], ac[1], y[1], y[2], p_az, p_el, o[O_LOS_E], o[O_LOS_D]
            )
            if code != 0:
                return k, NOT_FINITE, code, bad
            _store(cs, 0, st, N_CONTROLLER_STATE)
            if cp[C_EL + CH_SERVED] != 0.0:
                v_el = c_el
            if cp[C_AZ + CH_SERVED] != 0.0:
                v_az = c_az
        row = rec[k]
        _store(row, 0, o, N_OUTPUTS)
        row[REC_GYRO], row[REC_GYRO + 1], row[REC_GYRO + 2] = y[0], y[1], y[2]
        row[REC_V_AZ], row[REC_V_EL] = v_az, v_el
        # the gyro's sample k+1, from step k's true rate
        gs, yn, p = gyro_step(gyro_par, gyro_st, w_ar, w_ae, w_ad, gyro_noise, gyro_ptr[0])
        _store(gyro_st, 0, gs, N_GYRO_STATE)
        _store(y, 0, faulty_gyro_output(fault[k + 1], yn[0], yn[1], yn[2], y[0], y[1], y[2]), 3)
        gyro_ptr[0] = p
    return k1, DONE, 0, 0.0
