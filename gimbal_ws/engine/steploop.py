"""The engine's step loop: the one copy of the lockstep step order over the component kernels.

``run_steps`` advances steps k0..k1-1 of a run in the graph's order (docs/architecture.md):
the plant's outputs of step k, the gyro's initial output (k = 0), per controller the pick-off
reading and the controller step, then the gyro advanced with step k's true rate, and the plant
integrated over [t_k, t_k+1] with step k's voltages. Each of these is a kernel of the component
packages (gimbal_plant.kernels, gimbal_sensors.kernels, gimbal_control.kernels), the very functions
the core classes, and so the nodes, call. The plant's integration of step k is done at the top of
iteration k+1, so a call that must stop (a grid point's coefficients missing) stops before anything
of a step has happened and resumes there.

The same function runs interpreted (gimbal_ws.engine.run passes Python lists and tuples: plain floats
are what CPython computes fastest) or compiled by numba (gimbal_ws.engine.jit; the engine passes numpy
arrays of the same layouts, and the plant's and gyro's parameters as tuples). Rules: only kernels,
indexing and arithmetic; no objects, no raising.

The per-step record ``rec[k]`` (REC_* columns): the plant outputs (gimbal_plant.kernels.O_*), then
the gyro measurement and the voltages the controllers command.
"""

from __future__ import annotations

import math

from gimbal_common.delay_line import delay2, delay3, fill2, fill3
from gimbal_common.faults import (
    F_GYRO_DROP,
    F_LOSS_AZ,
    F_LOSS_EL,
    F_OPEN_AZ,
    F_OPEN_EL,
    F_PICKOFF_FAIL,
    F_STUCK_AZ,
    F_STUCK_EL,
)
from gimbal_common.timeouts import command_starved, input_stale
from gimbal_control.kernels import C_AZ, C_EL, CH_SERVED, N_CONTROLLER_STATE, controller_step, outer_axis_rate
from gimbal_plant.kernels import (
    N_OUTPUTS,
    N_STATE,
    O_EPS,
    O_EPS_D,
    O_ETA_D,
    O_LOS_D,
    O_LOS_E,
    O_R_AZ_D,
    O_R_EL_D,
    O_W_AD,
    O_W_AE,
    O_W_AR,
    P_KE_AZ,
    P_KE_EL,
    base_rate_slope,
    faulty_voltage,
    flexible,
    motor_angles,
    motor_rates,
    plant_outputs,
    plant_step,
    stuck_clamp,
    torque_row,
)
from gimbal_sensors.kernels import (
    N_GYRO_STATE,
    faulty_gyro_output,
    gyro_init,
    gyro_step,
    motor_side_rates,
    pickoff_draws,
    pickoff_measure,
)

REC_GYRO = N_OUTPUTS  # 3 columns: measured rate (r, e, d)
REC_V_AZ, REC_V_EL = N_OUTPUTS + 3, N_OUTPUTS + 4  # commanded armature voltages
N_REC = N_OUTPUTS + 5

DONE, NEED_COEFFICIENTS, NOT_FINITE = 0, 1, 2  # run_steps' status

# The loop's own state ``hold`` (what the graph's nodes keep between steps under a gyro_dropout):
H_GYRO_K = 0  # the step of the last gyro sample the controllers had
H_CMD_K = 1  # the last step a command was sent
H_V_AZ, H_V_EL = 2, 3  # the voltages the drive acts on at this step (held while no command comes)
H_VD_AZ, H_VD_EL = 4, 5  # those voltages through the drive's transport delay (gimbal_common.delay_line)
N_HOLD = 6
# ``timeouts``: (the controller's gyro timeout, the plant's watchdog), in periods (gimbal_common.timeouts)
T_GYRO, T_WATCHDOG = 0, 1


def initial_hold() -> list[float]:
    """``hold`` before step 0: no gyro sample and no command yet, 0 V."""
    return [-1.0e9, -1.0e9, 0.0, 0.0, 0.0, 0.0]


def _store(dst, d0, src, n) -> None:
    """dst[d0 : d0 + n] = src[0:n] element by element (compiled, a tuple assigned to an array slice
    goes through a generic sequence copy, ~30 ns more per call here)."""
    for i in range(n):
        dst[d0 + i] = src[i]


def run_steps(
    k0, k1, dt, base_w, base_wd, unb, rate_cmd, angle_cmd,
    plant_par, x, volt_line, table, have,
    gyro_par, gyro_st, gyro_line, y, gyro_noise, gyro_ptr,
    pick_par, pick_line, pick_noise, ctl_par, ctl_st, rec, fault, clamp, hold, timeouts,
):  # fmt: skip
    """Steps k0..k1-1 in place; returns (k, status, info, value) with k the step it stopped at.

    Inputs per step k: base_w[k] (base rate, rows 0..n), base_wd[k] (its derivative), unb[k] (eq (15)
    terms, gimbal_plant.kernels.U_*), rate_cmd[k] and angle_cmd[k] (elevation, azimuth; NaN where the
    run has none). Parameters and state per component: plant_par, x (plant state), volt_line (the
    drive's delay lines, gimbal_common.delay_line), table and have (ETDRK4 coefficients per grid
    point); gyro_par, gyro_st, gyro_line (the output's delay lines), y (the gyro output of step k), the
    run's gyro draws and the index of the next one (gyro_ptr[0]); per controller c: pick_par[c],
    pick_line[c] (its pick-off's delay lines), pick_noise[c] (its pick-off's draws), ctl_par[c],
    ctl_st[c]; fault[k] the fault row of step k
    (gimbal_common.faults F_*, n + 1 rows: the gyro's sample k+1 reads row k+1); clamp: the stuck
    rotors' clamp (gimbal_plant.kernels.stuck_clamp, NO_CLAMP before step 0); hold (H_*, initial_hold)
    and timeouts (T_*): a gyro_dropout as the graph lives it. A dropped sample does not reach the
    controllers, which run on the last one they had until it is more than timeouts[T_GYRO] steps old;
    then they skip the step (state held, no command: NaN in rec's voltages) and the drive holds the
    last command for timeouts[T_WATCHDOG] steps, then applies 0 V (the plant's watchdog). Output:
    rec[k] (REC_*; NaN gyro columns where no sample came).

    status DONE; NEED_COEFFICIENTS (info: the grid point whose table row must be filled before
    calling again from k); NOT_FINITE (info: controller_step's status, value: the input's value).
    """
    flex = flexible(plant_par)  # a structural mode: the drive and the pick-off see the motor side
    for k in range(k0, k1):
        if k > 0:  # the plant integrates step k-1 with its voltages
            j = k - 1
            w0, w1, fj = base_w[j], base_w[k], fault[j]
            wdi, wdj, wdk = base_rate_slope(w0[0], w0[1], w0[2], w1[0], w1[1], w1[2], dt)
            ke_az, ke_el = plant_par[P_KE_AZ], plant_par[P_KE_EL]
            m_az, m_el = motor_rates(plant_par, x)
            v_az = faulty_voltage(hold[H_VD_AZ], fj[F_LOSS_AZ], fj[F_OPEN_AZ], ke_az, m_az)
            v_el = faulty_voltage(hold[H_VD_EL], fj[F_LOSS_EL], fj[F_OPEN_EL], ke_el, m_el)
            uj = torque_row(unb[j], clamp)  # step j's clamp: set at its outputs, below
            g, _, _, xn = plant_step(
                plant_par, x, v_az, v_el, w0[0], w0[1], w0[2], wdi, wdj, wdk, uj, dt, table, have,
            )  # fmt: skip
            if g >= 0:
                return k, NEED_COEFFICIENTS, g, 0.0
            _store(x, 0, xn, N_STATE)
        w, wd, fk = base_w[k], base_wd[k], fault[k]
        r_az, r_el = motor_angles(plant_par, x)
        _store(clamp, 0, stuck_clamp(fk[F_STUCK_AZ], fk[F_STUCK_EL], clamp, r_az, r_el), 4)
        o = plant_outputs(plant_par, x, w[0], w[1], w[2], wd[0], wd[1], wd[2], torque_row(unb[k], clamp))
        w_ar, w_ae, w_ad = o[O_W_AR], o[O_W_AE], o[O_W_AD]
        if k == 0:
            gs, y0, p = gyro_init(gyro_par, w_ar, w_ae, w_ad, gyro_noise, gyro_ptr[0])
            _store(gyro_st, 0, gs, N_GYRO_STATE)
            fill3(gyro_line, y0[0], y0[1], y0[2])  # before sample 0 the output was y_0
            if fk[F_GYRO_DROP] == 0.0:
                _store(y, 0, faulty_gyro_output(fk, y0[0], y0[1], y0[2], y0[0], y0[1], y0[2]), 3)
                hold[H_GYRO_K] = 0.0
            gyro_ptr[0] = p
        # the controllers skip the step once their gyro sample is too old (gyro_dropout)
        skip = input_stale(k - hold[H_GYRO_K], timeouts[T_GYRO])
        # the controllers, each with its pick-off, on what the plant published for step k
        w_bk = outer_axis_rate(o[O_EPS], w_ar, w_ad)
        ed, pd, wbk, wae = o[O_ETA_D], o[O_EPS_D], w_bk, w_ae  # the pick-off's rates
        if flex:
            ed, pd, wbk, wae = motor_side_rates(ed, pd, wbk, wae, o[O_R_AZ_D], o[O_R_EL_D])
        rc, ac = rate_cmd[k], angle_cmd[k]
        v_az = v_el = 0.0
        for c in range(len(ctl_par)):
            pp = pick_par[c]
            p_az, p_el, _ = pickoff_measure(pp, ed, pd, wbk, wae, pick_noise[c], k * pickoff_draws(pp))
            line = pick_line[c]
            if k == 0:  # before the first reading the rate was the first reading's
                fill2(line, p_az, p_el)
            p_az, p_el = delay2(line, p_az, p_el)
            if fk[F_PICKOFF_FAIL] != 0.0:
                p_az = p_el = 0.0
            if skip:  # the pick-off's draws are indexed by step: nothing to keep in line
                continue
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
        if hold[H_GYRO_K] == k:
            row[REC_GYRO : REC_GYRO + 3] = y
        else:  # no sample of step k was sent
            row[REC_GYRO], row[REC_GYRO + 1], row[REC_GYRO + 2] = math.nan, math.nan, math.nan
        if skip:  # no command: the drive holds the last one, then the watchdog applies 0 V
            row[REC_V_AZ], row[REC_V_EL] = math.nan, math.nan
            if command_starved(k, hold[H_CMD_K], timeouts[T_WATCHDOG]):
                hold[H_V_AZ], hold[H_V_EL] = 0.0, 0.0
        else:
            row[REC_V_AZ], row[REC_V_EL] = v_az, v_el
            hold[H_CMD_K], hold[H_V_AZ], hold[H_V_EL] = k, v_az, v_el
        # what the drive applies over step k, through its delay (pushed once: the integration of
        # step k, at the top of iteration k + 1, may stop for coefficients and resume)
        hold[H_VD_AZ], hold[H_VD_EL] = delay2(volt_line, hold[H_V_AZ], hold[H_V_EL])
        # the gyro's sample k+1, from step k's true rate
        gs, yn, p = gyro_step(gyro_par, gyro_st, w_ar, w_ae, w_ad, gyro_noise, gyro_ptr[0])
        _store(gyro_st, 0, gs, N_GYRO_STATE)
        yn = delay3(gyro_line, yn[0], yn[1], yn[2])
        fn = fault[k + 1]
        if fn[F_GYRO_DROP] == 0.0:
            _store(y, 0, faulty_gyro_output(fn, yn[0], yn[1], yn[2], y[0], y[1], y[2]), 3)
            hold[H_GYRO_K] = k + 1
        gyro_ptr[0] = p
    return k1, DONE, 0, 0.0
