"""The in-process engine: base motion, plant, gyro, pick-off and controllers stepped in one loop.

It calls the same core step functions, with the same numbers, in the same order as the lockstep
node graph (docs/architecture.md), and encodes the same messages with the same CDR encoders, so its
recording equals the graph's to the last bit. It is the reference the graph is tested against and
the fast path for sweeps; ``run_engine`` returns the traces as arrays and optionally records an MCAP.
Two loops: the interpreted one below (the core objects, as the nodes use them) and, by default
when numba is importable, gimbal_ws.compiled (the same kernel functions compiled; bit-identical).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gimbal_common.timebase import step_time
from gimbal_control.controller import GimbalController
from gimbal_control.inputs import outer_axis_rate
from gimbal_plant.base import BaseMotion, CommandProfile
from gimbal_plant.plant import GimbalPlant
from gimbal_sensors.gyro import RateGyro

from gimbal_ws.runconfig import RunConfig
from gimbal_ws.traces import RunTraces


def _or_zero(v: float) -> float:
    return 0.0 if math.isnan(v) else v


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


def message_plan(objs: RunObjects) -> list[tuple[str, bytes]]:
    """The messages of one step in the order the graph's nodes publish them: (topic, a message of
    that stream encoded by ``gimbal_common.ros.wire`` at t = 0 with zero values, the template of
    the stream's layout). Base motion: clock, twist, accel, the commands of the run; plant: joint
    states, LOS rate and angle, disturbance, motor current; gyro; each controller's voltage."""
    from gimbal_common.ros import wire as m

    from gimbal_ws import schema as s

    z3 = (0.0, 0.0, 0.0)
    plan = [(s.CLOCK, m.clock(0)), (s.BASE_TWIST, m.base_twist(0, z3))]
    plan.append((s.BASE_ACCEL, m.base_accel(0, z3, z3)))
    if objs.has_rates:
        plan.append((s.CMD_LOS_RATE, m.los_command(0, 0.0, 0.0)))
    if objs.tracking:
        plan.append((s.CMD_LOS_ANGLE, m.los_command(0, 0.0, 0.0)))
    plan += [
        (s.JOINT_STATES, m.joint_states(0, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))),
        (s.LOS_RATE, m.los_rate(0, z3)),
        (s.LOS_ANGLE, m.los_angle(0, 0.0, 0.0)),
        (s.DISTURBANCE, m.disturbance(0, 0.0, 0.0, 0.0, 0.0)),
        (s.MOTOR_CURRENT, m.motor_current(0, (0.0, 0.0))),
        (s.GYRO, m.gyro(0, z3)),
    ]
    plan += [(s.MOTOR_VOLTAGE, m.motor_voltage(0, joints, [0.0] * len(joints))) for joints in objs.served]
    return plan


def encode_stream(topic: str, template: bytes, tr: RunTraces, stamps_ns) -> Any:
    """Every step's message of one stream, (n, L) uint8: the template's layout filled with the
    traces' values of the fields ``gimbal_ws.schema`` maps to that topic."""
    from gimbal_common.ros.ports import RECORDED as TOPICS

    from gimbal_ws import schema
    from gimbal_ws.recording.bulk import layout_of

    layout = layout_of(TOPICS[topic], template)
    if layout is None:
        raise ValueError(f"{topic}: no bulk layout for the template {template.hex()}")
    values = {}
    for f in schema.fields_of(topic):
        data = getattr(tr, f.name)
        for col, key in enumerate(f.source.keys):
            key = key if f.source.array is None else (f.source.array, key)
            if key in layout.slots:  # e.g. a per-channel controller's voltage carries one joint
                values[key] = data[:, col]
    return layout.encode(stamps_ns, values)


def _record(config: RunConfig, objs: RunObjects, tr: RunTraces, path: Path) -> None:
    """Write every step's messages (the very floats the step computed, in the order the nodes
    publish them, the bytes ``wire`` encodes) and then the base motion of step N, which the last
    step integrated towards: step 0 message by message (topics register on first use, as a
    recorder sees them), steps 1..N-1 a stream at a time (``RunWriter.write_block``)."""
    import numpy as np
    from gimbal_common.ros import wire as m
    from gimbal_common.ros.ports import RECORDED as TOPICS

    from gimbal_ws import schema
    from gimbal_ws.recording.writer import RunWriter

    n, dt_ns = tr.n_steps, config.dt_ns
    stamps = np.arange(n, dtype=np.int64) * dt_ns
    plan = message_plan(objs)
    payloads = [encode_stream(topic, template, tr, stamps) for topic, template in plan]
    writer = RunWriter(path, config.metadata())
    try:
        if n:
            for (topic, _), rows in zip(plan, payloads, strict=True):
                writer.add_topic(topic, TOPICS[topic])
                writer.write(topic, rows[0].tobytes(), 0, 0)
            writer.write_block([t for t, _ in plan], [p[1:] for p in payloads], stamps[1:])
        base_end = objs.base_motion.sample(step_time(config.n_steps, config.dt))
        t_ns = n * dt_ns
        for topic, data in (
            (schema.BASE_TWIST, m.base_twist(t_ns, base_end.omega)),
            (schema.BASE_ACCEL, m.base_accel(t_ns, base_end.omega_dot, base_end.linear_accel)),
        ):
            writer.add_topic(topic, TOPICS[topic])
            writer.write(topic, data, t_ns, t_ns)
    finally:
        writer.close()


def run_engine(
    config: RunConfig,
    record: Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    compiled: bool | None = None,
    timings: dict[str, float] | None = None,
) -> RunTraces:
    """Simulate ``config`` for its n_steps; return the traces (and write a bag at ``record``: its
    messages are the traces, a test checks ``load_traces(record)`` equals them).

    ``compiled``: None runs the numba-compiled loop (gimbal_ws.compiled, the same kernels, bit-identical
    traces) when numba is importable and the interpreted loop otherwise; True insists on the
    compiled loop; False runs the interpreted one. A run the compiled loop refuses (a non-finite
    input) runs interpreted, which raises the precise error. ``timings`` (if given) receives the
    wall seconds of ``stepping_s`` (objects built, loop run) and ``recording_s``.
    """
    t0 = time.perf_counter()
    tr = None
    objs = RunObjects(config)
    if compiled is None or compiled:
        from gimbal_ws.compiled import Unsupported, run_compiled

        try:
            tr = run_compiled(config, objs, progress)
        except Unsupported:
            if compiled:
                raise
            objs = RunObjects(config)  # the compiled attempt drew from the noise generators
    if tr is None:
        tr = _run_interpreted(config, objs, progress)
    t1 = time.perf_counter()
    if record is not None:
        _record(config, objs, tr, record)
    if timings is not None:
        timings.update(stepping_s=t1 - t0, recording_s=time.perf_counter() - t1)
    return tr


def _run_interpreted(
    config: RunConfig, objs: RunObjects, progress: Callable[[int, int], None] | None = None
) -> RunTraces:
    """The reference loop: the core objects stepped in the graph's order."""
    dt, n = config.dt, config.n_steps
    plant, gyro, base_motion, commands = objs.plant, objs.gyro, objs.base_motion, objs.commands
    controllers, pickoffs, served = objs.controllers, objs.pickoffs, objs.served
    has_rates, tracking = objs.has_rates, objs.tracking

    tr = RunTraces.empty(n)
    tr.metadata = config.trace_metadata()
    y = None
    base_next = base_motion.sample(step_time(0, dt))
    for k in range(n):
        t = step_time(k, dt)
        base = base_next
        base_next = base_motion.sample(step_time(k + 1, dt))
        rate_el, rate_az, angle_el, angle_az = commands.sample(t)
        # What the controller receives from the base-motion node's messages.
        cmd = (_or_zero(rate_el), _or_zero(rate_az), _or_zero(angle_el), _or_zero(angle_az))
        out = plant.outputs(base)
        w_ar, w_ae, w_ad = out.omega_A
        w_ar, w_ae, w_ad = float(w_ar), float(w_ae), float(w_ad)
        if y is None:
            y = gyro.initial_output((w_ar, w_ae, w_ad))
        gyro_k = (float(y[0]), float(y[1]), float(y[2]))
        v = {"azimuth": 0.0, "elevation": 0.0}
        for ctl, pick, joints in zip(controllers, pickoffs, served, strict=True):
            p_az, p_el = pick.measure(out.eta_d, out.eps_d, outer_axis_rate(out.eps, w_ar, w_ad), w_ae)
            v_az, v_el = ctl.step(
                cmd[0] if has_rates else math.nan,
                cmd[1] if has_rates else math.nan,
                cmd[2] if tracking else math.nan,
                cmd[3] if tracking else math.nan,
                gyro_k,
                p_az,
                p_el,
                out.los_angle_e if tracking else math.nan,
                out.los_angle_d if tracking else math.nan,
            )
            mine = {"azimuth": v_az, "elevation": v_el}
            v.update((j, float(mine[j])) for j in joints)
        _store(tr, k, t, cmd, has_rates, tracking, out, gyro_k, v, base)
        y = gyro.step((w_ar, w_ae, w_ad))
        plant.step(v["azimuth"], v["elevation"], base, dt, base_next=base_next)
        if progress is not None and k % 1000 == 0:
            progress(k, n)
    return tr


def _store(tr: RunTraces, k: int, t: float, cmd, has_rates, tracking, out, gyro_k, v, base) -> None:
    tr.t[k] = t
    if has_rates:
        tr.cmd_los_rate[k] = (cmd[0], cmd[1])
    if tracking:
        tr.cmd_los_angle[k] = (cmd[2], cmd[3])
    tr.los_rate[k] = out.omega_A
    tr.los_angle[k] = (out.los_angle_e, out.los_angle_d)
    tr.gyro[k] = gyro_k
    tr.joint_position[k] = (out.eta, out.eps)
    tr.joint_velocity[k] = (out.eta_d, out.eps_d)
    tr.motor_torque[k] = (out.torque_motor_az, out.torque_motor_el)
    tr.motor_current[k] = (out.current_az, out.current_el)
    tr.voltage[k] = (v["azimuth"], v["elevation"])
    tr.disturbance_dynamic[k] = (out.disturbance_dynamic_az, out.disturbance_dynamic_el)
    tr.disturbance_static[k] = (out.disturbance_static_az, out.disturbance_static_el)
    tr.base_omega[k] = base.omega
    tr.base_omega_dot[k] = base.omega_dot
    tr.base_linear_accel[k] = base.linear_accel
