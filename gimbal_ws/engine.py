"""The in-process engine: base motion, plant, gyro, pick-off and controllers stepped in one loop.

It calls the same core step functions, with the same numbers, in the same order as the lockstep
node graph (docs/architecture.md), and encodes the same messages with the same CDR encoders, so its
recording equals the graph's to the last bit. It is the reference the graph is tested against and
the fast path for sweeps; ``run_engine`` returns the traces as arrays and optionally records an MCAP.
One loop, gimbal_ws.steploop.run_steps, over the kernels the core classes call: interpreted, or by
default (when numba is importable) compiled by gimbal_ws.jit; bit-identical traces.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
from gimbal_common.timebase import step_time
from gimbal_control.controller import GimbalController, input_error
from gimbal_plant.base import BaseMotion, BaseSample, CommandProfile
from gimbal_plant.plant import GimbalPlant
from gimbal_plant.profiles import Constant
from gimbal_sensors.gyro import RateGyro

from gimbal_control import kernels as ck
from gimbal_plant import kernels as pk
from gimbal_sensors import kernels as sk
from gimbal_ws import jit, steploop
from gimbal_ws.runconfig import RunConfig
from gimbal_ws.traces import RunTraces

CHUNK = 1000  # steps per call of the loop (progress is reported between calls)


class RunObjects:
    """The core objects of one run, built from its config as the nodes build theirs; shared by both
    engine loops and the recording. The gyro's and pick-offs' generators are consumed by a run:
    build fresh objects for another."""

    def __init__(self, config: RunConfig) -> None:
        self.plant_params, self.gyro_params, ctl_ps = config.core_objects()
        dt = config.dt
        self.plant = GimbalPlant(self.plant_params)
        self.gyro = RateGyro(self.gyro_params, dt, seed=config.gyro_seed)
        self.controllers = [GimbalController(p, dt) for p in ctl_ps]
        self.pickoffs = [c.make_pickoff(config.pickoff_seed) for c in self.controllers]
        # joints each controller publishes, in the voltage message's order
        self.served = [[j for j in ("azimuth", "elevation") if j in p.served()] for p in ctl_ps]
        self.base_motion = BaseMotion.from_spec(config.motion["base"])
        self.commands = CommandProfile.from_spec(config.motion["commands"])
        self.has_rates = self.commands.rate_el is not None or self.commands.rate_az is not None
        self.tracking = self.commands.has_angles


class _Recorder:
    """Writes each step's messages as the graph's nodes publish them (the same CDR encoders,
    ``gimbal_common.ros.wire``, in the same order)."""

    def __init__(self, path: Path, config: RunConfig) -> None:
        from gimbal_common.ros import ports
        from gimbal_common.ros import topics as tp
        from gimbal_common.ros import wire as m

        from gimbal_ws.recording.qos import offered
        from gimbal_ws.recording.writer import RunWriter

        self.m, self.tp, self.types = m, tp, ports.RECORDED
        self.offered = offered  # the QoS the nodes publish each topic with
        self.writer = RunWriter(path, config.metadata(), derive_tf=True)
        self.registered: set[str] = set()

    def write_cdr(self, topic: str, data: bytes, t_ns: int) -> None:
        if topic not in self.registered:
            self.writer.add_topic(topic, self.types[topic], self.offered(topic))
            self.registered.add(topic)
        self.writer.write(topic, data, t_ns, t_ns)

    def write_run(self, tr: RunTraces, dt_ns: int, has_rates: bool, tracking: bool,
                  served: list[list[str]], base_end: BaseSample) -> None:  # fmt: skip
        """Every step's messages, from the traces (the very floats the step computed), in the order
        the nodes publish them; then the base motion of step N, which the last step integrated
        towards."""
        m, tp = self.m, self.tp
        w = self.write_cdr
        rows = zip(
            tr.cmd_los_rate.tolist(), tr.cmd_los_angle.tolist(), tr.joint_position.tolist(),
            tr.joint_velocity.tolist(), tr.motor_torque.tolist(), tr.los_rate.tolist(), tr.los_angle.tolist(),
            tr.disturbance_dynamic.tolist(), tr.disturbance_static.tolist(), tr.gyro.tolist(),
            tr.voltage.tolist(), tr.base_omega.tolist(), tr.base_omega_dot.tolist(),
            tr.base_linear_accel.tolist(), strict=True,
        )  # fmt: skip
        for k, (
            rate,
            angle,
            pos,
            vel,
            eff,
            los_rate,
            los_angle,
            dyn,
            st,
            gyro,
            volt,
            w_b,
            wd_b,
            a_b,
        ) in enumerate(rows):
            t_ns = k * dt_ns
            w(tp.CLOCK, m.clock(t_ns), t_ns)
            w(tp.BASE_TWIST, m.base_twist(t_ns, w_b), t_ns)
            w(tp.BASE_ACCEL, m.base_accel(t_ns, wd_b, a_b), t_ns)
            if has_rates:
                w(tp.CMD_LOS_RATE, m.los_command(t_ns, rate[0], rate[1]), t_ns)
            if tracking:
                w(tp.CMD_LOS_ANGLE, m.los_command(t_ns, angle[0], angle[1]), t_ns)
            w(tp.JOINT_STATES, m.joint_states(t_ns, pos, vel, eff), t_ns)
            w(tp.LOS_RATE, m.los_rate(t_ns, los_rate), t_ns)
            w(tp.LOS_ANGLE, m.los_angle(t_ns, los_angle[0], los_angle[1]), t_ns)
            w(tp.DISTURBANCE, m.disturbance(t_ns, dyn[0], dyn[1], st[0], st[1]), t_ns)
            w(tp.GYRO, m.gyro(t_ns, gyro), t_ns)
            v = {"azimuth": volt[0], "elevation": volt[1]}
            for joints in served:
                w(tp.MOTOR_VOLTAGE, m.motor_voltage(t_ns, joints, [v[j] for j in joints]), t_ns)
        t_ns = len(tr.t) * dt_ns
        w(tp.BASE_TWIST, m.base_twist(t_ns, base_end.omega), t_ns)
        w(tp.BASE_ACCEL, m.base_accel(t_ns, base_end.omega_dot, base_end.linear_accel), t_ns)

    def close(self) -> dict[str, int]:
        return self.writer.close()


def run_engine(
    config: RunConfig,
    record: Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    compiled: bool | None = None,
) -> RunTraces:
    """Simulate ``config`` for its n_steps; return the traces (and write a bag at ``record``).

    ``compiled``: None runs the loop compiled by numba (gimbal_ws.jit: the same function and
    kernels, bit-identical traces) when numba is importable and interpreted otherwise; True insists
    on the compiled loop; False runs it interpreted. A non-finite controller input raises ValueError
    naming the channel and the input, as the controller does.
    """
    loop = None
    if compiled is None or compiled:
        try:
            loop = jit.loop()
        except jit.Unsupported:
            if compiled:
                raise
    objs = RunObjects(config)
    tr = run_loop(config, objs, loop, progress)
    if record is not None:
        _record(config, objs, tr, record)
    return tr


def _record(config: RunConfig, objs: RunObjects, tr: RunTraces, path: Path) -> None:
    base_end = objs.base_motion.sample(step_time(config.n_steps, config.dt))
    rec = _Recorder(path, config)
    try:
        rec.write_run(tr, config.dt_ns, objs.has_rates, objs.tracking, objs.served, base_end)
    finally:
        rec.close()


def run_loop(
    config: RunConfig,
    objs: RunObjects,
    compiled_loop: Callable | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> RunTraces:
    """The traces of ``steploop.run_steps`` over the run's core objects: the function itself
    (interpreted, over lists and tuples) or ``compiled_loop`` (gimbal_ws.jit.loop(), over numpy
    arrays). Everything a step reads that does not depend on the state is prepared here: base
    motion, commands and eq (15) terms sampled with the core's own objects, and every noise draw
    of the run from the components' seeded generators, in their kernels' order."""
    dt, n = config.dt, config.n_steps
    plant, gyro, controllers, pickoffs = objs.plant, objs.gyro, objs.controllers, objs.pickoffs
    arrays = compiled_loop is not None
    step_fn = compiled_loop if arrays else steploop.run_steps

    def rows(a: np.ndarray):  # numpy for the compiled loop, Python floats for the interpreter
        return np.ascontiguousarray(a, dtype=float) if arrays else a.tolist()

    tr = RunTraces.empty(n)
    ts = [step_time(k, dt) for k in range(n + 1)]
    tr.t[:] = ts[:n]
    # BaseMotion.sample and CommandProfile.sample, a column at a time (the same signal calls).
    base_w, base_wd = np.empty((n + 1, 3)), np.empty((n + 1, 3))
    for i, sig in enumerate(objs.base_motion.omega_profiles):
        base_w[:, i], base_wd[:, i] = _both_column(sig, ts)
    lin = np.empty((n, 3))
    for i, sig in enumerate(objs.base_motion.linear_accel_profiles):
        lin[:, i] = _value_column(sig, ts[:n])
    # eq (15) terms per step: GimbalPlant.unbalance_inputs where the acceleration's bits change, held
    changed = np.ones(n, dtype=bool)
    bits = lin.view(np.int64)
    changed[1:] = np.any(bits[1:] != bits[:-1], axis=1)
    terms = [plant.unbalance_inputs(tuple(lin[k].tolist())) for k in np.flatnonzero(changed)]
    unb = np.array(terms, dtype=float).reshape(-1, pk.N_UNBALANCE)[np.cumsum(changed) - 1]
    c = objs.commands
    cmds = np.empty((n, 4))
    for i, sig in enumerate((c.rate_el, c.rate_az, c.angle_el, c.angle_az)):
        cmds[:, i] = math.nan if sig is None else _value_column(sig, ts[:n])
    cmds = np.where(np.isnan(cmds), 0.0, cmds)  # what the controller receives from the messages
    nan2 = np.full((n, 2), math.nan)
    rate_cmd = cmds[:, 0:2] if objs.has_rates else nan2
    angle_cmd = cmds[:, 2:4] if objs.tracking else nan2
    if objs.has_rates:
        tr.cmd_los_rate[:] = rate_cmd
    if objs.tracking:
        tr.cmd_los_angle[:] = angle_cmd
    tr.base_omega[:] = base_w[:n]
    tr.base_omega_dot[:] = base_wd[:n]
    tr.base_linear_accel[:] = lin

    # parameters and state, as the core objects pack them
    plant_par = plant.kernel_params
    h = plant.substep_length(dt)
    if arrays:
        table, have = np.zeros((pk.GRID, pk.N_COEFFICIENTS)), np.zeros(pk.GRID, dtype=np.bool_)
    else:
        table, have = [None] * pk.GRID, [False] * pk.GRID
    gyro_par = gyro.kernel_params
    n_draws = sk.gyro_init_draws(gyro_par) + n * sk.gyro_step_draws(gyro_par)
    gyro_noise = gyro.draw_noise(n_draws) or [0.0]
    pick_noise = []
    for pick in pickoffs:
        draws = n * sk.pickoff_draws(pick.kernel_params)
        pick_noise.append(pick.draw_noise(draws) if draws else [0.0] * (2 * n))
    ctl_par = [ctl.kernel_params for ctl in controllers]
    ctl_st = [list(ctl.kernel_state) for ctl in controllers]
    pick_par = [pick.kernel_params for pick in pickoffs]
    x, gyro_st, y = list(plant.state), list(gyro.state), [0.0, 0.0, 0.0]
    if arrays:
        vec = np.asarray
        plant_par, x, gyro_par, gyro_st, y = vec(plant_par), vec(x), vec(gyro_par), vec(gyro_st), vec(y)
        gyro_noise, pick_noise = vec(gyro_noise, dtype=float), vec(pick_noise, dtype=float).reshape(-1, 2 * n)
        pick_par = vec(pick_par, dtype=float).reshape(-1, sk.N_PICKOFF_PARAMS)
        ctl_par = vec(ctl_par, dtype=float).reshape(-1, ck.N_CONTROLLER_PARAMS)
        ctl_st = vec(ctl_st, dtype=float).reshape(-1, ck.N_CONTROLLER_STATE)
        gyro_ptr = np.zeros(1, dtype=np.int64)
        rec = np.zeros((n, steploop.N_REC))
    else:
        gyro_ptr = [0]
        rec = [[0.0] * steploop.N_REC for _ in range(n)]
    args = (
        dt, rows(base_w), rows(base_wd), rows(unb), rows(rate_cmd), rows(angle_cmd),
        plant_par, x, table, have, gyro_par, gyro_st, y, gyro_noise, gyro_ptr,
        pick_par, pick_noise, ctl_par, ctl_st, rec,
    )  # fmt: skip
    k = 0
    while k < n:
        if progress is not None and k % CHUNK == 0:
            progress(k, n)
        k, status, info, value = step_fn(k, min(n, k - k % CHUNK + CHUNK), *args)
        if status == steploop.NEED_COEFFICIENTS:
            table[info], have[info] = plant.coefficients(h, int(info)), True
        elif status == steploop.NOT_FINITE:
            raise ValueError(input_error(int(info), float(value)))
    _fill(tr, np.asarray(rec, dtype=float).reshape(n, steploop.N_REC))
    tr.metadata = config.trace_metadata()
    return tr


def _fill(tr: RunTraces, rec: np.ndarray) -> None:
    """The traces' step columns from the loop's record (steploop.REC_*, gimbal_plant.kernels.O_*)."""
    tr.los_rate[:] = rec[:, [pk.O_W_AR, pk.O_W_AE, pk.O_W_AD]]
    tr.los_angle[:] = rec[:, [pk.O_LOS_E, pk.O_LOS_D]]
    tr.gyro[:] = rec[:, steploop.REC_GYRO : steploop.REC_GYRO + 3]
    tr.joint_position[:] = rec[:, [pk.O_ETA, pk.O_EPS]]
    tr.joint_velocity[:] = rec[:, [pk.O_ETA_D, pk.O_EPS_D]]
    tr.motor_torque[:] = rec[:, [pk.O_TM_AZ, pk.O_TM_EL]]
    tr.voltage[:] = rec[:, [steploop.REC_V_AZ, steploop.REC_V_EL]]
    tr.disturbance_dynamic[:] = rec[:, [pk.O_TD_AZ, pk.O_TD_EL]]
    tr.disturbance_static[:] = rec[:, [pk.O_TS_AZ, pk.O_TS_EL]]


def _both_column(sig, ts: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """(values, derivatives) of one signal at ts (Signal.both; a Constant is filled at once)."""
    if isinstance(sig, Constant):
        return np.full(len(ts), float(sig.level)), np.zeros(len(ts))
    pairs = np.array([sig.both(t) for t in ts], dtype=float).reshape(len(ts), 2)
    return pairs[:, 0], pairs[:, 1]


def _value_column(sig, ts: list[float]) -> np.ndarray:
    if isinstance(sig, Constant):
        return np.full(len(ts), float(sig.level))
    return np.array([sig.value(t) for t in ts], dtype=float)
