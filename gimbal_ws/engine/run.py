"""The in-process engine: base motion, plant, gyro, pick-off and controllers stepped in one loop.

It calls the same core step functions, with the same numbers, in the same order as the lockstep
node graph (docs/architecture.md), and encodes the same messages with the same CDR encoders, so its
recording equals the graph's to the last bit. It is the reference the graph is tested against and
the fast path for sweeps; ``run_engine`` returns the traces as arrays and optionally records an MCAP.
One loop, gimbal_ws.engine.steploop.run_steps, over the kernels the core classes call: interpreted, or by
default (when numba is installed) compiled (gimbal_ws.engine.jit: ahead of time, gimbal_ws.engine.aot, or by
numba's JIT); bit-identical traces.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from gimbal_common.timebase import step_time
from gimbal_common.timeouts import GYRO_TIMEOUT_PERIODS, WATCHDOG_PERIODS
from gimbal_control.controller import GimbalController, input_error
from gimbal_plant.base import BaseMotion, CommandProfile, DisturbanceTorque
from gimbal_plant.plant import GimbalPlant
from gimbal_plant.profiles import Constant
from gimbal_sensors.gyro import RateGyro

from gimbal_common import faults as faults_mod
from gimbal_control import kernels as ck
from gimbal_plant import kernels as pk
from gimbal_sensors import kernels as sk
from gimbal_ws.common.errors import UserError
from gimbal_ws.common.memo import Memo, freeze
from gimbal_ws.engine import jit, steploop
from gimbal_ws.rundata.runconfig import RunConfig
from gimbal_ws.rundata.traces import RunTraces

CHUNK = 1000  # steps per call of the loop (progress is reported between calls)
# Steps recorded at a time (their messages encoded, then written as one block): a few MB of
# messages that the allocator hands back for the next slab, where the whole run at once touched
# ~70 MB of fresh memory (a 20 s run), each page's first touch a fault costing the kernel time.
SLAB_STEPS = 2048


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
        self.disturbance_torque = DisturbanceTorque.from_spec(config.disturbance_torque)
        self.has_rates = self.commands.rate_el is not None or self.commands.rate_az is not None
        self.tracking = self.commands.has_angles


def message_plan(config: RunConfig, objs: RunObjects) -> list[tuple[str, bytes]]:
    """The messages of one step in the order the graph's nodes publish them
    (``gimbal_common.ros.ports.step_messages``): (topic, a message of that stream encoded by
    ``gimbal_common.ros.wire`` at t = 0 with zero values, the template of the stream's layout)."""
    from gimbal_common.ros import ports
    from gimbal_common.ros import wire as m

    z3 = (0.0, 0.0, 0.0)
    joints = (0.0,) * (4 if objs.plant_params.flexible else 2)  # the motor side of a structural mode
    zero = {
        ports.t.CLOCK: lambda: m.clock(0),
        ports.t.BASE_TWIST: lambda: m.base_twist(0, z3),
        ports.t.BASE_ACCEL: lambda: m.base_accel(0, z3, z3),
        ports.t.CMD_LOS_RATE: lambda: m.los_command(0, 0.0, 0.0),
        ports.t.CMD_LOS_ANGLE: lambda: m.los_command(0, 0.0, 0.0),
        ports.t.JOINT_STATES: lambda: m.joint_states(0, joints, joints, joints),
        ports.t.LOS_RATE: lambda: m.los_rate(0, z3),
        ports.t.LOS_ANGLE: lambda: m.los_angle(0, 0.0, 0.0),
        ports.t.DISTURBANCE: lambda: m.disturbance(0, 0.0, 0.0, 0.0, 0.0),
        ports.t.MOTOR_CURRENT: lambda: m.motor_current(0, (0.0, 0.0)),
        ports.t.GYRO: lambda: m.gyro(0, z3),
    }
    # each controller's voltage carries the joints it serves
    served = dict(zip(config.controller_names(), objs.served, strict=True))
    plan = []
    for node, topic in ports.step_messages(config.node_names(), config.port_shape()):
        if topic == ports.t.MOTOR_VOLTAGE:
            plan.append((topic, m.motor_voltage(0, served[node], [0.0] * len(served[node]))))
        else:
            plan.append((topic, zero[topic]()))
    return plan


def stream_layout(topic: str, template: bytes) -> Any:
    """The bulk layout (gimbal_ws.recording.bulk) of a stream's messages, from its template."""
    from gimbal_common.ros.ports import RECORDED as TOPICS

    from gimbal_ws.recording.bulk import layout_of

    layout = layout_of(TOPICS[topic], template)
    if layout is None:
        raise ValueError(f"{topic}: no bulk layout for the template {template.hex()}")
    return layout


def encode_stream(
    topic: str, template: bytes, tr: RunTraces, stamps_ns, steps: slice = slice(None), layout: Any = None
) -> Any:
    """Every step's message of one stream (of ``steps`` only: ``stamps_ns`` are theirs), (n, L)
    uint8: the template's layout (``layout``, else found from it) filled with the traces' values of
    the fields ``gimbal_ws.rundata.layout`` maps to that topic."""
    from gimbal_ws.rundata import layout as schema

    layout = layout or stream_layout(topic, template)
    values = {}
    for f in schema.fields_of(topic):
        data = getattr(tr, f.name)
        for col, key in enumerate(f.source.keys):
            key = key if f.source.array is None else (f.source.array, key)
            if key in layout.slots:  # e.g. a per-channel controller's voltage carries one joint
                values[key] = data[steps, col]
    return layout.encode(stamps_ns, values)


def _record(config: RunConfig, objs: RunObjects, tr: RunTraces, path: Path) -> None:
    """Write every step's messages (the very floats the step computed, in the order the nodes
    publish them, the bytes ``wire`` encodes) and then the base motion of step N, which the last
    step integrated towards: step 0 message by message (topics register on first use, as a
    recorder sees them), steps 1..N-1 a stream at a time (``RunWriter.write_block``), SLAB_STEPS
    steps a block."""
    import numpy as np
    from gimbal_common.ros import wire as m
    from gimbal_common.ros.ports import RECORDED as TOPICS

    from gimbal_ws.recording.qos import offered  # the QoS the nodes publish each topic with
    from gimbal_ws.recording.writer import RunWriter
    from gimbal_ws.rundata import layout as schema

    n, dt_ns = tr.n_steps, config.dt_ns
    stamps = np.arange(n, dtype=np.int64) * dt_ns
    plan = message_plan(config, objs)
    writer = RunWriter(path, config.metadata(config.node_parameters()), derive_tf=True)
    unsent = _unsent(plan, objs, tr)
    try:
        if n:
            for topic, _ in plan:
                writer.add_topic(topic, TOPICS[topic], offered(topic))
            if unsent is None:
                layouts = [stream_layout(topic, template) for topic, template in plan]  # once a stream
                for (topic, template), layout in zip(plan, layouts, strict=True):
                    first = encode_stream(topic, template, tr, stamps[:1], slice(0, 1), layout)
                    writer.write(topic, first[0].tobytes(), 0, 0)
                for k in range(1, n, SLAB_STEPS):  # the same bytes as one block (write_block)
                    steps = slice(k, min(n, k + SLAB_STEPS))
                    payloads = [
                        encode_stream(topic, template, tr, stamps[steps], steps, layout)
                        for (topic, template), layout in zip(plan, layouts, strict=True)
                    ]
                    writer.write_block([t for t, _ in plan], payloads, stamps[steps])
            else:  # a gyro_dropout: what the nodes did not send, or sent empty, message by message
                payloads = [encode_stream(topic, template, tr, stamps) for topic, template in plan]
                for k in range(n):
                    t_ns = int(stamps[k])
                    for j, ((topic, _), rows) in enumerate(zip(plan, payloads, strict=True)):
                        what = unsent[j][k]
                        if what == _EMPTY:
                            writer.write(topic, m.motor_voltage(t_ns, [], []), t_ns, t_ns)
                        elif what == _SENT:
                            writer.write(topic, rows[k].tobytes(), t_ns, t_ns)
        base_end = objs.base_motion.sample(step_time(config.n_steps, config.dt))
        t_ns = n * dt_ns
        for topic, data in (
            (schema.BASE_TWIST, m.base_twist(t_ns, base_end.omega)),
            (schema.BASE_ACCEL, m.base_accel(t_ns, base_end.omega_dot, base_end.linear_accel)),
        ):
            writer.add_topic(topic, TOPICS[topic], offered(topic))
            writer.write(topic, data, t_ns, t_ns)
    finally:
        writer.close()


_SENT, _NOT_SENT, _EMPTY = 0, 1, 2  # what a node sent of a stream at a step (_unsent)


def _unsent(plan, objs: RunObjects, tr: RunTraces):
    """Per stream of ``plan`` and step: _SENT, or under a gyro_dropout (NaN in the traces where no
    sample came or no command was sent, gimbal_ws.engine.steploop) _NOT_SENT for a missing gyro sample and
    _EMPTY for a controller's skipped step (an empty voltage message, as the node sends); None when
    everything was sent (the run's recording is then written a block at a time)."""
    import numpy as np

    from gimbal_ws.rundata import layout as schema

    lost = np.isnan(tr.gyro).all(axis=1)
    quiet = np.isnan(tr.voltage)
    if not lost.any() and not quiet.any():
        return None
    out = []
    served = iter(objs.served)
    for topic, _ in plan:
        flags = np.full(tr.n_steps, _SENT, dtype=np.int8)
        if topic == schema.GYRO:
            flags[lost] = _NOT_SENT
        elif topic == schema.MOTOR_VOLTAGE:
            cols = [schema.column("voltage", j) for j in next(served)]
            flags[quiet[:, cols].all(axis=1)] = _EMPTY
        out.append(flags)
    return out


def run_engine(
    config: RunConfig,
    record: Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    compiled: bool | None = None,
    timings: dict[str, float] | None = None,
) -> RunTraces:
    """Simulate ``config`` for its n_steps; return the traces (and write a bag at ``record``: its
    messages are the traces, a test checks ``load_traces(record)`` equals them).

    ``compiled``: None runs the loop compiled by numba (gimbal_ws.engine.jit: the same function and
    kernels, bit-identical traces, ahead of time where built) when numba is installed and
    interpreted otherwise; True insists
    on the compiled loop; False runs it interpreted. A non-finite controller input raises ValueError
    naming the channel and the input, as the controller does. ``timings`` (if given) receives the
    wall seconds of ``stepping_s`` (objects built, loop run) and ``recording_s``.
    """
    t0 = time.perf_counter()
    loop = None
    if compiled is None or compiled:
        try:
            loop = jit.loop()
        except jit.Unsupported:
            if compiled:
                raise
    kills = faults_mod.kills(config.fault_list(), config.dt)
    if kills:
        raise UserError(
            f"{config.scenario}: faults: node_kill ({', '.join(n for n, _ in kills)}) needs the node graph"
            " (--engine graph): the in-process engine has no nodes to kill"
        )
    objs = RunObjects(config)
    tr = run_loop(config, objs, loop, progress)
    t1 = time.perf_counter()
    if record is not None:
        _record(config, objs, tr, record)
    if timings is not None:
        timings.update(stepping_s=t1 - t0, recording_s=time.perf_counter() - t1)
    return tr


def run_loop(
    config: RunConfig,
    objs: RunObjects,
    compiled_loop: Callable | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> RunTraces:
    """The traces of ``steploop.run_steps`` over the run's core objects: the function itself
    (interpreted, over lists and tuples) or ``compiled_loop`` (gimbal_ws.engine.jit.loop(), over numpy
    arrays). Everything a step reads that does not depend on the state is prepared here: base
    motion, commands and eq (15) terms sampled with the core's own objects, and every noise draw
    of the run from the components' seeded generators, in their kernels' order."""
    dt, n = config.dt, config.n_steps
    plant, gyro, controllers, pickoffs = objs.plant, objs.gyro, objs.controllers, objs.pickoffs
    arrays = compiled_loop is not None
    fill_coefficients = jit.coefficients() if arrays else None

    def rows(a: np.ndarray):  # numpy for the compiled loop, Python floats for the interpreter
        return np.ascontiguousarray(a, dtype=float) if arrays else a.tolist()

    tr = RunTraces.empty(n)
    ts = _times(n, dt)
    tr.t[:] = ts[:n]
    # BaseMotion.sample and CommandProfile.sample, a column at a time (the same signal calls).
    base_w, base_wd = np.empty((n + 1, 3)), np.empty((n + 1, 3))
    for i, sig in enumerate(objs.base_motion.omega_profiles):
        base_w[:, i], base_wd[:, i] = _both_column(sig, ts, dt)
    lin = np.empty((n, 3))
    for i, sig in enumerate(objs.base_motion.linear_accel_profiles):
        lin[:, i] = _value_column(sig, ts[:n], dt)
    # eq (15) terms per step: GimbalPlant.unbalance_inputs where the acceleration's bits change, held
    changed = np.ones(n, dtype=bool)
    bits = lin.view(np.int64)
    differs = bits[1:] != bits[:-1]
    changed[1:] = differs[:, 0] | differs[:, 1] | differs[:, 2]  # any(axis=1) of 3 columns: ~15x the time
    terms = [plant.unbalance_inputs(tuple(lin[k].tolist())) for k in np.flatnonzero(changed)]
    unb = np.zeros((n, pk.N_UNBALANCE))
    unb[:, : pk.U_TX_AZ] = np.array(terms, dtype=float).reshape(-1, pk.U_TX_AZ)[np.cumsum(changed) - 1]
    # the external disturbance torques, sampled at t_k and held (as the plant node does)
    tx = objs.disturbance_torque
    for col, sig in ((pk.U_TX_AZ, tx.azimuth), (pk.U_TX_EL, tx.elevation)):
        if sig is not None:
            unb[:, col] = _value_column(sig, ts[:n], dt)
    c = objs.commands
    cmds = np.empty((n, 4))
    for i, sig in enumerate((c.rate_el, c.rate_az, c.angle_el, c.angle_az)):
        cmds[:, i] = math.nan if sig is None else _value_column(sig, ts[:n], dt)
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
    plant_par = tuple(plant.kernel_params)  # fixed-size parameters as tuples (see gimbal_ws.engine.jit)
    # the substep and its hard-stop check (GimbalPlant.substep_length), once for equal parameters:
    # a study's loops share their plant
    h = _SUBSTEPS.get((objs.plant_params, dt), lambda: plant.substep_length(dt))
    if arrays:  # shared with the runs of an equal plant (a study's loops): see _TABLES
        table, have = _TABLES.get((np.array(plant_par).tobytes(), h), _empty_table)
        # the grid points the last run of this scenario and loop on this step grid passed (a row is a
        # function of the plant and its grid point alone), filled before the loop starts: a study's
        # runs pass where the previous one did, so the loop rarely stops for a row
        route = (config.scenario, config.loop, n, dt, h)
        for g in _ROUTES.get(route, tuple):
            if not have[g]:
                fill_coefficients(plant_par, h, int(g), table[g])
                have[g] = True
    else:
        table, have = [None] * pk.GRID, [False] * pk.GRID
    gyro_par = gyro.kernel_params
    n_draws = sk.gyro_init_draws(gyro_par) + n * sk.gyro_step_draws(gyro_par)
    gyro_noise = gyro.draw_noise(n_draws) or [0.0]
    pick_noise = []
    quiet = np.zeros(2 * n) if arrays else [0.0] * (2 * n)  # a pick-off without noise reads zeros
    for pick in pickoffs:
        draws = n * sk.pickoff_draws(pick.kernel_params)
        pick_noise.append(pick.draw_noise(draws) if draws else quiet)
    ctl_par = [ctl.kernel_params for ctl in controllers]
    ctl_st = [list(ctl.kernel_state) for ctl in controllers]
    pick_par = [pick.kernel_params for pick in pickoffs]
    gyro_par = tuple(gyro_par)
    x, gyro_st, y = list(plant.state), list(gyro.state), [0.0, 0.0, 0.0]
    # the delay lines the holders start with (gimbal_common.delay_line), a row per pick-off
    volt_line, gyro_line = list(plant.voltage_line), list(gyro.line)
    width = max(len(pick.line) for pick in pickoffs)
    pick_line = [list(pick.line) + [0.0] * (width - len(pick.line)) for pick in pickoffs]
    if arrays:
        vec = np.asarray
        x, gyro_st, y = vec(x), vec(gyro_st), vec(y)
        volt_line, gyro_line = vec(volt_line, dtype=float), vec(gyro_line, dtype=float)
        pick_line = vec(pick_line, dtype=float).reshape(-1, width)
        gyro_noise, pick_noise = vec(gyro_noise, dtype=float), vec(pick_noise, dtype=float).reshape(-1, 2 * n)
        pick_par = vec(pick_par, dtype=float).reshape(-1, sk.N_PICKOFF_PARAMS)
        ctl_par = vec(ctl_par, dtype=float).reshape(-1, ck.N_CONTROLLER_PARAMS)
        ctl_st = vec(ctl_st, dtype=float).reshape(-1, ck.N_CONTROLLER_STATE)
        gyro_ptr = np.zeros(1, dtype=np.int64)
        rec = np.zeros((n, steploop.N_REC))
    else:
        gyro_ptr = [0]
        rec = [[0.0] * steploop.N_REC for _ in range(n)]
    faults = config.fault_list()
    if faults:
        fault = np.array([faults_mod.fault_row(faults, k, dt) for k in range(n + 1)], dtype=float)
    else:  # every row is NO_FAULT (fault_row's answer without faults), at once
        fault = np.tile(np.array(faults_mod.NO_FAULT, dtype=float), (n + 1, 1))
    clamp, hold = list(pk.NO_CLAMP), steploop.initial_hold()
    if arrays:
        clamp, hold = np.asarray(clamp, dtype=float), np.asarray(hold, dtype=float)
    timeouts = (float(GYRO_TIMEOUT_PERIODS), float(WATCHDOG_PERIODS))
    args = (
        dt, rows(base_w), rows(base_wd), rows(unb), rows(rate_cmd), rows(angle_cmd),
        plant_par, x, volt_line, table, have, gyro_par, gyro_st, gyro_line, y, gyro_noise, gyro_ptr,
        pick_par, pick_line, pick_noise, ctl_par, ctl_st, rec, rows(fault.reshape(n + 1, faults_mod.N_FAULT)),
        clamp, hold, timeouts,
    )  # fmt: skip
    # the loop for these arguments (jit.loop()'s check of their layout made once, not every call)
    step_fn = (
        getattr(compiled_loop, "for_args", lambda _: compiled_loop)(args) if arrays else steploop.run_steps
    )
    k = 0
    while k < n:
        if progress is not None and k % CHUNK == 0:
            progress(k, n)
        k, status, info, value = step_fn(k, min(n, k - k % CHUNK + CHUNK), *args)
        if status == steploop.NEED_COEFFICIENTS:  # the same kernel, compiled or interpreted
            if fill_coefficients is not None:
                fill_coefficients(plant_par, h, int(info), table[info])
            else:
                table[info] = plant.coefficients(h, int(info))
            have[info] = True
        elif status == steploop.NOT_FINITE:
            raise ValueError(input_error(int(info), float(value)))
    rec = np.asarray(rec, dtype=float).reshape(n, steploop.N_REC)
    if arrays:
        _ROUTES.put(route, _passed(rec[:, pk.O_EPS]))
    _fill(tr, rec, objs.plant_params.flexible)
    tr.metadata = config.trace_metadata(objs.plant_params)
    # what gimbal_ws.analysis.metrics would otherwise parse back from metadata['params']['plant']
    tr.metadata["plant_kernel_params"] = tuple(plant.kernel_params)
    return tr


def _passed(eps: np.ndarray) -> tuple[int, ...]:
    """The grid points (gimbal_plant.kernels.grid_index) of an elevation path through ``eps``: every
    point between the nearest to its least and to its largest value (the path is continuous)."""
    if not eps.size or not np.isfinite(eps).all():
        return ()
    per_rad = pk.GRID / (2.0 * math.pi)
    lo, hi = round(float(eps.min()) * per_rad), round(float(eps.max()) * per_rad)
    return tuple(g % pk.GRID for g in range(lo, hi + 1))


# The traces' step columns in the loop's record (steploop.REC_*, gimbal_plant.kernels.O_*).
_COLUMNS = (
    ("los_rate", (pk.O_W_AR, pk.O_W_AE, pk.O_W_AD)),
    ("los_angle", (pk.O_LOS_E, pk.O_LOS_D)),
    ("gyro", (steploop.REC_GYRO, steploop.REC_GYRO + 1, steploop.REC_GYRO + 2)),
    ("joint_position", (pk.O_ETA, pk.O_EPS)),
    ("joint_velocity", (pk.O_ETA_D, pk.O_EPS_D)),
    ("motor_torque", (pk.O_TM_AZ, pk.O_TM_EL)),
    ("motor_current", (pk.O_I_AZ, pk.O_I_EL)),
    ("voltage", (steploop.REC_V_AZ, steploop.REC_V_EL)),
    ("disturbance_dynamic", (pk.O_TD_AZ, pk.O_TD_EL)),
    ("disturbance_static", (pk.O_TS_AZ, pk.O_TS_EL)),
)
# the motor side, published only with a structural mode (NaN otherwise)
_FLEXIBLE_COLUMNS = (
    ("motor_position", (pk.O_R_AZ, pk.O_R_EL)),
    ("motor_velocity", (pk.O_R_AZ_D, pk.O_R_EL_D)),
    ("shaft_torque", (pk.O_TSH_AZ, pk.O_TSH_EL)),
)


def _fill(tr: RunTraces, rec: np.ndarray, flexible: bool) -> None:
    """The traces' step columns from the loop's record, each taken straight into its trace."""
    for name, cols in _COLUMNS + (_FLEXIBLE_COLUMNS if flexible else ()):
        np.take(rec, cols, axis=1, out=getattr(tr, name))


# The coefficient tables of recent plants (kernels.etd_coefficients' rows, filled as the loop needs
# them, and which rows are filled), by the plant's kernel parameters and substep: a row is a function
# of those and of its grid point only, so runs of an equal plant (the loops of a study's run) share
# one table, the rows one run filled saving the next its fills (1 MB a table).
_TABLES = Memo(4)


def _empty_table() -> tuple[np.ndarray, np.ndarray]:
    return np.zeros((pk.GRID, pk.N_COEFFICIENTS)), np.zeros(pk.GRID, dtype=np.bool_)


# The grid points whose coefficient rows recent runs filled, by scenario and step grid (run_loop).
_ROUTES = Memo(8)


# Substeps of recent plants, by their parameters and control step (GimbalPlant.substep_length: a
# refused plant raises every time, nothing is kept for it).
_SUBSTEPS = Memo(8)


# Sampled signals of recent runs (a study's runs share their base motion and commands): the step
# times by (n, dt), a signal's column by its spec, the grid and whether values or both.
_SAMPLED = Memo(48)


def _times(n: int, dt: float) -> list[float]:
    """The step times t_0..t_n (a shared list: read it, do not change it)."""
    return _SAMPLED.get(("t", n, dt), lambda: [step_time(k, dt) for k in range(n + 1)])


def _sampled(what: str, sig, ts: list[float], dt: float, make: Callable[[], Any]) -> Any:
    """``make()``'s read-only arrays, shared by the runs that sample an equal signal on the same grid
    (keyed by the signal's spec, which determines it)."""

    def build() -> Any:
        out = make()
        for a in out if isinstance(out, tuple) else (out,):
            a.setflags(write=False)
        return out

    return _SAMPLED.get((what, type(sig).__qualname__, freeze(sig.to_spec()), len(ts), dt), build)


def _both_column(sig, ts: list[float], dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(values, derivatives) of one signal at ts (Signal.both; a Constant is filled at once)."""
    if isinstance(sig, Constant):
        return np.full(len(ts), float(sig.level)), np.zeros(len(ts))

    def make() -> tuple[np.ndarray, np.ndarray]:
        pairs = np.array([sig.both(t) for t in ts], dtype=float).reshape(len(ts), 2)
        return pairs[:, 0].copy(), pairs[:, 1].copy()

    return _sampled("both", sig, ts, dt, make)


def _value_column(sig, ts: list[float], dt: float) -> np.ndarray:
    if isinstance(sig, Constant):
        return np.full(len(ts), float(sig.level))
    return _sampled("value", sig, ts, dt, lambda: np.array([sig.value(t) for t in ts], dtype=float))
