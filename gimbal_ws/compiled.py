"""The in-process engine's loop compiled with numba: the same kernels, the same order, ~18x faster.

``gimbal_ws.engine.run_engine`` uses this when numba is importable (``compiled=None``). The loop
below is the interpreted engine's step (engine._run_interpreted) written once more over arrays;
every number in it comes from the kernel functions the nodes run (gimbal_plant.kernels,
gimbal_sensors.kernels, gimbal_control.kernels, dynamics.accelerations_fast,
inputs.outer_axis_rate), compiled here with ``register_jitable`` — the interpreter runs the very
same functions in the nodes. Base motion,
commands and the static-unbalance inputs are sampled beforehand in Python with the core's own
objects; the gyro's and pick-offs' normal draws are drawn beforehand from their seeded generators
in the order the classes draw them (one numpy stream gives the same numbers drawn one at a time
or all at once). tests/test_engine_compiled.py checks compiled == interpreted, bit for bit.

Compiled code is cached on disk (``~/.cache/gimbal_ws/numba/<hash of the kernels' sources>``, or
$GIMBAL_NUMBA_CACHE): the first run in a fresh environment compiles for ~6 s (bench/: 6.3 s).
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from gimbal_control.inputs import outer_axis_rate
from gimbal_control.kernels import pi_step, tracking_rate_command
from gimbal_plant.kernels import clip_voltage, etdrk4_substep, grid_index, outputs
from gimbal_sensors.kernels import bias_instability_step, gyro_filter_step, gyro_measure, pickoff_sense

from gimbal_ws.runconfig import RunConfig
from gimbal_ws.traces import RunTraces

if TYPE_CHECKING:
    from gimbal_ws.engine import RunObjects

CHUNK = 1000  # steps per call of the compiled loop (progress is reported between calls)
DONE, NEED_COEFFICIENTS, NOT_FINITE = 0, 1, 2


class Unsupported(Exception):
    """This run cannot use the compiled loop (the caller runs the interpreted engine instead)."""


def _kernel_sources() -> list[Path]:
    import gimbal_control.inputs
    import gimbal_control.kernels
    import gimbal_plant.dynamics
    import gimbal_plant.kernels
    import gimbal_sensors.kernels

    mods = (
        gimbal_plant.kernels,
        gimbal_plant.dynamics,
        gimbal_sensors.kernels,
        gimbal_control.kernels,
        gimbal_control.inputs,
    )
    return [Path(m.__file__) for m in mods] + [Path(__file__)]


def _cache_dir() -> Path:
    """numba's cache invalidates on the decorated function's own file only; keying the directory on
    every kernel source (and numba's version) makes an edited kernel recompile."""
    import numba

    h = hashlib.sha256(numba.__version__.encode())
    for p in _kernel_sources():
        h.update(p.read_bytes())
    root = os.environ.get("GIMBAL_NUMBA_CACHE") or Path.home() / ".cache" / "gimbal_ws" / "numba"
    return Path(root) / h.hexdigest()[:16]


_LOOP = None


def _compiled_loop():
    """The numba-compiled loop (compiled or loaded from the cache on first use)."""
    global _LOOP
    if _LOOP is not None:
        return _LOOP
    try:
        import numba
        from numba.extending import register_jitable
    except ImportError as e:  # pragma: no cover - numba is in requirements; a bare install may lack it
        raise Unsupported(f"numba is not importable ({e})") from e
    from gimbal_control import inputs as ci
    from gimbal_control import kernels as ck
    from gimbal_plant import dynamics
    from gimbal_plant import kernels as pk
    from gimbal_sensors import kernels as sk

    for f in (
        dynamics.accelerations_fast,
        pk.grid_index,
        pk.clip_voltage,
        pk.friction,
        pk.remainder,
        pk.etdrk4_substep,
        pk.outputs,
        sk.gyro_filter_step,
        sk.bias_instability_step,
        sk.quantize,
        sk.gyro_measure,
        sk.pickoff_sense,
        ck.pi_step,
        ck.tracking_rate_command,
        ci.outer_axis_rate,
        _measure,
    ):
        register_jitable(f)
    cache = True
    try:
        d = _cache_dir()
        d.mkdir(parents=True, exist_ok=True)
        numba.config.CACHE_DIR = str(d)
    except OSError:
        cache = False  # no writable cache: compile in every process
    _LOOP = numba.njit(cache=cache, nogil=True)(_loop)
    return _LOOP


def _loop(
    k0,
    k1,
    n_sub,
    dt,
    x,
    base_w,
    base_wd,
    unb,
    mc,
    volt,
    cg,
    a,
    b,
    table,
    have,
    g_state,
    g_coef,
    g_scale,
    g_bias,
    g_par,
    g_noise,
    g_ptr,
    y,
    pk_par,
    pk_noise,
    trk_t,
    lp,
    pi_par,
    pi_state,
    rate_cmd,
    angle_cmd,
    o_los_rate,
    o_los_angle,
    o_gyro,
    o_pos,
    o_vel,
    o_torque,
    o_current,
    o_volt,
    o_dyn,
    o_static,
):
    """Steps k0..k1-1 in place; returns (k where it stopped, status, grid point it needs)."""
    h = dt / n_sub
    c = np.empty(24)
    c[:8] = mc
    c[12:18] = a
    c[18:24] = b
    arw, limit, lsb, bi_phi, bi_std, steady, gauss_markov, bi_sigma = g_par
    for k in range(k0, k1):
        if not have[grid_index(x[1])]:
            return k, NEED_COEFFICIENTS, grid_index(x[1])
        k_el, theta_m, k_az, psi_m, ph_el, ph_az = unb[k]
        wpi, wpj, wpk = base_w[k]
        dpi, dpj, dpk = base_wd[k]
        o = outputs(
            x[0],
            x[1],
            x[2],
            x[3],
            x[4],
            x[5],
            x[6],
            x[7],
            wpi,
            wpj,
            wpk,
            dpi,
            dpj,
            dpk,
            k_el,
            theta_m,
            k_az,
            psi_m,
            mc,
            cg[0],
            cg[1],
            a,
            b,
        )
        eta, eps, eta_d, eps_d, war, wae, wad = o[0], o[1], o[2], o[3], o[4], o[5], o[6]
        if k == 0:  # RateGyro.initial_output
            if steady:
                g_state[0], g_state[1], g_state[2], g_state[3], g_state[4], g_state[5] = (
                    war,
                    0.0,
                    wae,
                    0.0,
                    wad,
                    0.0,
                )
            if bi_std > 0.0 and gauss_markov:
                i = g_ptr[0]
                g_state[6], g_state[7], g_state[8] = (
                    bi_sigma * g_noise[i],
                    bi_sigma * g_noise[i + 1],
                    bi_sigma * g_noise[i + 2],
                )
                g_ptr[0] = i + 3
            y[0], y[1], y[2] = _measure(g_state, g_scale, g_bias, arw, limit, lsb, g_noise, g_ptr)
        v_az, v_el = 0.0, 0.0
        for ctl in range(trk_t.shape[0]):
            src, std, q = pk_par[ctl]
            if src == 0.0:  # inertial
                az_in, el_in = outer_axis_rate(eps, war, wad), wae
            else:
                az_in, el_in = eta_d, eps_d
            p_az = pickoff_sense(az_in, std, pk_noise[ctl, k, 0], q)
            p_el = pickoff_sense(el_in, std, pk_noise[ctl, k, 1], q)
            for m in range(lp.shape[0]):
                if lp[m, 0] != ctl:
                    continue
                el = lp[m, 1] == 1
                inner = lp[m, 2] == 1
                ch = 0 if el else 1
                if trk_t[ctl] > 0.0:
                    cmd = tracking_rate_command(angle_cmd[k, ch], o[18] if el else o[19], trk_t[ctl])
                else:
                    cmd = rate_cmd[k, ch]
                gy = y[1] if el else y[2]
                po = p_el if el else p_az
                if not (math.isfinite(cmd) and math.isfinite(gy) and (not inner or math.isfinite(po))):
                    return k, NOT_FINITE, 0
                kp, ki, pdt, lim, tus, aw, kb = pi_par[m, 0]
                u, pi_state[m, 0, 0], _ = pi_step(
                    kp, ki, pdt, lim, tus == 1.0, int(aw), kb, pi_state[m, 0, 0], pi_state[m, 0, 1], cmd - gy
                )
                pi_state[m, 0, 1] = cmd - gy
                if inner:
                    kp, ki, pdt, lim, tus, aw, kb = pi_par[m, 1]
                    e = u - po
                    u, pi_state[m, 1, 0], _ = pi_step(
                        kp, ki, pdt, lim, tus == 1.0, int(aw), kb, pi_state[m, 1, 0], pi_state[m, 1, 1], e
                    )
                    pi_state[m, 1, 1] = e
                if el:
                    v_el = u
                else:
                    v_az = u
        o_los_rate[k, 0], o_los_rate[k, 1], o_los_rate[k, 2] = war, wae, wad
        o_los_angle[k, 0], o_los_angle[k, 1] = o[18], o[19]
        o_gyro[k, 0], o_gyro[k, 1], o_gyro[k, 2] = y[0], y[1], y[2]
        o_pos[k, 0], o_pos[k, 1] = eta, eps
        o_vel[k, 0], o_vel[k, 1] = eta_d, eps_d
        o_torque[k, 0], o_torque[k, 1] = o[12], o[13]
        o_current[k, 0], o_current[k, 1] = o[10], o[11]
        o_volt[k, 0], o_volt[k, 1] = v_az, v_el
        o_dyn[k, 0], o_dyn[k, 1] = o[14], o[15]
        o_static[k, 0], o_static[k, 1] = o[16], o[17]
        # RateGyro.step with the true rate of step k
        xs = gyro_filter_step(
            g_state[0],
            g_state[1],
            g_state[2],
            g_state[3],
            g_state[4],
            g_state[5],
            g_coef[0],
            g_coef[1],
            g_coef[2],
            g_coef[3],
            g_coef[4],
            g_coef[5],
            war,
            wae,
            wad,
        )
        for i in range(6):
            g_state[i] = xs[i]
        if bi_std > 0.0:
            i = g_ptr[0]
            g_state[6], g_state[7], g_state[8] = bias_instability_step(
                bi_phi, bi_std, g_state[6], g_state[7], g_state[8], g_noise[i], g_noise[i + 1], g_noise[i + 2]
            )
            g_ptr[0] = i + 3
        y[0], y[1], y[2] = _measure(g_state, g_scale, g_bias, arw, limit, lsb, g_noise, g_ptr)
        # GimbalPlant.step(v_az, v_el, base_k, dt, base_next=base_k+1)
        u_az = clip_voltage(v_az, volt[0], volt[1], volt[2], volt[3], x[2])
        u_el = clip_voltage(v_el, volt[5], volt[6], volt[7], volt[8], x[3])
        f_az = u_az / volt[4]
        f_el = u_el / volt[9]
        w0i, w0j, w0k = base_w[k]
        w1i, w1j, w1k = base_w[k + 1]
        wdi, wdj, wdk = (w1i - w0i) / dt, (w1j - w0j) / dt, (w1k - w0k) / dt
        c[8], c[9], c[10], c[11] = k_az, k_el, ph_az, ph_el
        z0, z1, z2, z3, z4, z5, le, ld = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
        for j in range(n_sub):
            g = grid_index(z1)
            z0, z1, z2, z3, z4, z5, le, ld = etdrk4_substep(
                z0,
                z1,
                z2,
                z3,
                z4,
                z5,
                le,
                ld,
                j * h,
                h,
                w0i,
                w0j,
                w0k,
                wdi,
                wdj,
                wdk,
                f_az,
                f_el,
                c,
                table[g],
            )
        x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7] = z0, z1, z2, z3, z4, z5, le, ld
    return k1, DONE, 0


def _measure(g_state, g_scale, g_bias, arw, limit, lsb, g_noise, g_ptr):
    """RateGyro._measure: the ARW draw (when arw > 0), then gyro_measure."""
    nr = ne = nd = 0.0
    if arw > 0.0:
        i = g_ptr[0]
        nr, ne, nd = g_noise[i], g_noise[i + 1], g_noise[i + 2]
        g_ptr[0] = i + 3
    return gyro_measure(
        g_state[0],
        g_state[2],
        g_state[4],
        g_scale[0],
        g_scale[1],
        g_scale[2],
        g_bias[0],
        g_bias[1],
        g_bias[2],
        g_state[6],
        g_state[7],
        g_state[8],
        arw,
        nr,
        ne,
        nd,
        limit,
        lsb,
    )


def run_compiled(
    config: RunConfig, objs: RunObjects, progress: Callable[[int, int], None] | None = None
) -> RunTraces:
    """The traces ``engine.run_engine(config)`` returns, from the compiled loop over the run's core
    objects ``objs``. Raises Unsupported when numba is missing or an input is not finite (the
    interpreted engine then raises the precise error)."""
    from gimbal_common.timebase import step_time
    from gimbal_control.kernels import ANTI_WINDUP_CODES
    from gimbal_plant.kernels import GRID

    loop = _compiled_loop()
    plant_p, gyro_p = objs.plant_params, objs.gyro_params
    dt, n = config.dt, config.n_steps
    plant, gyro, controllers, pickoffs = objs.plant, objs.gyro, objs.controllers, objs.pickoffs
    base_motion, commands = objs.base_motion, objs.commands
    has_rates, tracking = objs.has_rates, objs.tracking

    tr = RunTraces.empty(n)
    ts = [step_time(k, dt) for k in range(n + 1)]
    tr.t[:] = ts[:n]
    # BaseMotion.sample and CommandProfile.sample, a column at a time (the same signal calls).
    base_w, base_wd = np.empty((n + 1, 3)), np.empty((n + 1, 3))
    for i, sig in enumerate(base_motion.omega_profiles):
        base_w[:, i], base_wd[:, i] = _both_column(sig, ts)
    lin = np.empty((n, 3))
    for i, sig in enumerate(base_motion.linear_accel_profiles):
        lin[:, i] = _value_column(sig, ts[:n])
    unb = np.empty((n, 6))
    prev = None
    for k in range(n):  # GimbalPlant._unbalance per step, computed again only when the bits change
        row = lin[k]
        if prev is None or row.tobytes() != prev.tobytes():
            terms = plant._unbalance(tuple(float(v) for v in row))
            prev = row
        unb[k] = terms
    cmds = np.empty((n, 4))
    for i, sig in enumerate((commands.rate_el, commands.rate_az, commands.angle_el, commands.angle_az)):
        cmds[:, i] = math.nan if sig is None else _value_column(sig, ts[:n])
    cmds = np.where(np.isnan(cmds), 0.0, cmds)  # what the controller receives from the messages
    nan2 = np.full((n, 2), math.nan)
    rate_cmd = np.ascontiguousarray(cmds[:, 0:2]) if has_rates else nan2
    angle_cmd = np.ascontiguousarray(cmds[:, 2:4]) if tracking else nan2
    if has_rates:
        tr.cmd_los_rate[:] = rate_cmd
    if tracking:
        tr.cmd_los_angle[:] = angle_cmd
    tr.base_omega[:] = base_w[:n]
    tr.base_omega_dot[:] = base_wd[:n]
    tr.base_linear_accel[:] = lin

    p = plant_p
    ma, me = p.motor_azimuth, p.motor_elevation
    mc = np.array(plant._motor_const, dtype=float)
    volt = np.array(
        [
            ma.voltage_limit,
            ma.current_limit,
            ma.resistance,
            ma.back_emf_constant,
            ma.inductance,
            me.voltage_limit,
            me.current_limit,
            me.resistance,
            me.back_emf_constant,
            me.inductance,
        ]
    )
    cg = np.array([p.inner.cg_angle, p.outer.cg_angle])
    a, b = np.array(plant._a), np.array(plant._b)
    n_sub = p.integrator.substeps
    h = dt / n_sub
    table = np.zeros((GRID, 124))
    have = np.zeros(GRID, dtype=np.bool_)

    def fill(g: int) -> None:
        table[g] = plant._flat_coeffs(h, g)
        have[g] = True

    if n_sub > 1:  # grid points of later substeps are only known inside the step
        for g in range(GRID):
            fill(g)

    # The gyro's normal draws, in RateGyro's order: initial (Gauss-Markov start, ARW), then per step
    # (bias instability, ARW).
    bi = gyro_p.bias_instability
    bi_on, arw_on = gyro._bi_std > 0.0, gyro._arw_std > 0.0
    draws = 3 * ((bi_on and bi.model == "gauss_markov") + arw_on + n * (bi_on + arw_on))
    g_noise = gyro._rng.standard_normal(draws) if draws else np.zeros(3)
    g_par = np.array(
        [
            gyro._arw_std,
            gyro._limit,
            gyro._lsb,
            gyro._bi_phi,
            gyro._bi_std,
            gyro_p.initial_state == "steady",
            bi.model == "gauss_markov",
            gyro._bi_sigma,
        ],
        dtype=float,
    )

    n_ctl = len(controllers)
    pk_par = np.array([[0.0 if pk.params.source == "inertial" else 1.0, pk._std, pk._lsb] for pk in pickoffs])
    pk_noise = np.zeros((n_ctl, n, 2))
    for i, pk in enumerate(pickoffs):
        if pk._std > 0.0:
            pk_noise[i] = pk._rng.standard_normal(2 * n).reshape(n, 2)
    trk_t = np.array([c.tracking.time_constant if c.tracking is not None else 0.0 for c in controllers])
    rows, pars = [], []
    for i, c in enumerate(controllers):
        for ch, lo in c.loops.items():
            rows.append((i, ch == "elevation", lo.inner is not None))
            pis = [lo.outer, lo.inner if lo.inner is not None else lo.outer]
            pars.append(
                [
                    [
                        q.kp,
                        q.ki,
                        q.dt,
                        q.limit,
                        q.discretization == "tustin",
                        ANTI_WINDUP_CODES[q.anti_windup],
                        q.kb,
                    ]
                    for q in pis
                ]
            )
    lp = np.array(rows, dtype=np.int64).reshape(-1, 3)
    pi_par = np.array(pars, dtype=float).reshape(-1, 2, 7)
    pi_state = np.zeros((len(rows), 2, 2))

    x = np.array(plant.state, dtype=float)
    g_state = np.zeros(9)
    g_coef = np.array(gyro._coef)
    g_ptr = np.zeros(1, dtype=np.int64)
    y = np.zeros(3)
    # Everything the loop reads and writes, after (k0, k1): _loop's parameters in order.
    loop_args = (
        n_sub,
        dt,
        x,
        base_w,
        base_wd,
        unb,
        mc,
        volt,
        cg,
        a,
        b,
        table,
        have,
        g_state,
        g_coef,
        np.array(gyro._scale3),
        np.array(gyro._bias3),
        g_par,
        g_noise,
        g_ptr,
        y,
        pk_par,
        pk_noise,
        trk_t,
        lp,
        pi_par,
        pi_state,
        rate_cmd,
        angle_cmd,
        tr.los_rate,
        tr.los_angle,
        tr.gyro,
        tr.joint_position,
        tr.joint_velocity,
        tr.motor_torque,
        tr.motor_current,
        tr.voltage,
        tr.disturbance_dynamic,
        tr.disturbance_static,
    )
    k = 0
    while k < n:
        if progress is not None and k % CHUNK == 0:
            progress(k, n)
        k_end = min(n, k - k % CHUNK + CHUNK)
        k, status, g = loop(k, k_end, *loop_args)
        if status == NEED_COEFFICIENTS:
            fill(int(g))
        elif status == NOT_FINITE:
            raise Unsupported("a controller input is not finite")
    tr.metadata = config.trace_metadata()
    return tr


def _both_column(sig, ts: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """(values, derivatives) of one signal at ts (Signal.both; a Constant is filled at once)."""
    from gimbal_plant.profiles import Constant

    if isinstance(sig, Constant):
        return np.full(len(ts), float(sig.level)), np.zeros(len(ts))
    pairs = np.array([sig.both(t) for t in ts], dtype=float).reshape(len(ts), 2)
    return pairs[:, 0], pairs[:, 1]


def _value_column(sig, ts: list[float]) -> np.ndarray:
    from gimbal_plant.profiles import Constant

    if isinstance(sig, Constant):
        return np.full(len(ts), float(sig.level))
    return np.array([sig.value(t) for t in ts], dtype=float)
