"""The in-process engine: base motion, plant, gyro, pick-off and controllers stepped in one loop.

It calls the same core step functions, with the same numbers, in the same order as the lockstep
node graph (docs/architecture.md), and encodes the same messages with the same CDR encoders, so its
recording equals the graph's to the last bit. It is the reference the graph is tested against and
the fast path for sweeps; ``run_engine`` returns the traces as arrays and optionally records an MCAP.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

from gimbal_control.controller import GimbalController
from gimbal_control.inputs import outer_axis_rate
from gimbal_plant.base import BaseMotion, BaseSample, CommandProfile
from gimbal_plant.plant import GimbalPlant
from gimbal_plant.timebase import step_time
from gimbal_sensors.gyro import RateGyro

from gimbal_ws.runconfig import RunConfig
from gimbal_ws.traces import RunTraces


def _or_zero(v: float) -> float:
    return 0.0 if math.isnan(v) else v


class _Recorder:
    """Writes each step's messages as the graph's nodes publish them (the same CDR encoders,
    ``gimbal_plant.ros.wire``, in the same order)."""

    def __init__(self, path: Path, config: RunConfig) -> None:
        from gimbal_plant.ros import topics as tp
        from gimbal_plant.ros import wire as m

        from gimbal_ws.recording.writer import RunWriter

        self.m, self.tp = m, tp
        self.writer = RunWriter(path, config.metadata())
        self.registered: set[str] = set()

    def write_cdr(self, topic: str, data: bytes, t_ns: int) -> None:
        if topic not in self.registered:
            self.writer.add_topic(topic, self.tp.TYPES[topic])
            self.registered.add(topic)
        self.writer.write(topic, data, t_ns, t_ns)

    def step(self, k: int, t_ns: int, base: BaseSample, cmd: tuple, tracking: bool, has_rates: bool,
             out, gyro_y, volts: list[tuple[list[str], list[float]]]) -> None:  # fmt: skip
        m, tp = self.m, self.tp
        self.write_cdr(tp.CLOCK, m.clock(t_ns), t_ns)
        self.write_cdr(tp.BASE_TWIST, m.base_twist(t_ns, base.omega), t_ns)
        self.write_cdr(tp.BASE_ACCEL, m.base_accel(t_ns, base.omega_dot, base.linear_accel), t_ns)
        if has_rates:
            self.write_cdr(tp.CMD_LOS_RATE, m.los_command(t_ns, cmd[0], cmd[1]), t_ns)
        if tracking:
            self.write_cdr(tp.CMD_LOS_ANGLE, m.los_command(t_ns, cmd[2], cmd[3]), t_ns)
        pos, vel, eff = (out.eta, out.eps), (out.eta_d, out.eps_d), (out.torque_motor_az, out.torque_motor_el)
        self.write_cdr(tp.JOINT_STATES, m.joint_states(t_ns, pos, vel, eff), t_ns)
        self.write_cdr(tp.LOS_RATE, m.los_rate(t_ns, out.omega_A), t_ns)
        self.write_cdr(tp.LOS_ANGLE, m.los_angle(t_ns, out.los_angle_e, out.los_angle_d), t_ns)
        self.write_cdr(
            tp.DISTURBANCE,
            m.disturbance(
                t_ns,
                out.disturbance_dynamic_az,
                out.disturbance_dynamic_el,
                out.disturbance_static_az,
                out.disturbance_static_el,
            ),
            t_ns,
        )
        self.write_cdr(tp.GYRO, m.gyro(t_ns, gyro_y), t_ns)
        for joints, values in volts:
            self.write_cdr(tp.MOTOR_VOLTAGE, m.motor_voltage(t_ns, joints, values), t_ns)

    def base_only(self, t_ns: int, base: BaseSample) -> None:
        m, tp = self.m, self.tp
        self.write_cdr(tp.BASE_TWIST, m.base_twist(t_ns, base.omega), t_ns)
        self.write_cdr(tp.BASE_ACCEL, m.base_accel(t_ns, base.omega_dot, base.linear_accel), t_ns)

    def close(self) -> dict[str, int]:
        return self.writer.close()


def run_engine(
    config: RunConfig,
    record: Path | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> RunTraces:
    """Simulate ``config`` for its n_steps; return the traces (and write a bag at ``record``)."""
    plant_p, gyro_p, ctl_ps = config.core_objects()
    dt, dt_ns, n = config.dt, config.dt_ns, config.n_steps
    plant = GimbalPlant(plant_p)
    gyro = RateGyro(gyro_p, dt, seed=config.gyro_seed)
    controllers = [GimbalController(p, dt) for p in ctl_ps]
    pickoffs = [c.make_pickoff(config.pickoff_seed) for c in controllers]
    served = [[j for j in ("azimuth", "elevation") if j in p.served()] for p in ctl_ps]
    base_motion = BaseMotion.from_spec(config.motion["base"])
    commands = CommandProfile.from_spec(config.motion["commands"])
    has_rates = commands.rate_el is not None or commands.rate_az is not None
    tracking = commands.has_angles
    rec = _Recorder(record, config) if record is not None else None

    tr = RunTraces.empty(n)
    tr.metadata = {
        "scenario": config.scenario,
        "loop": config.loop,
        "kind": config.kind,
        "torque_constant_az": float(plant_p.to_flat()["motor.azimuth.torque_constant"]),
        "torque_constant_el": float(plant_p.to_flat()["motor.elevation.torque_constant"]),
        "metrics": config.metric_settings,
    }
    y = None
    base_next = base_motion.sample(step_time(0, dt))
    try:
        for k in range(n):
            t_ns = k * dt_ns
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
            volts_msgs = []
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
                values = [float(mine[j]) for j in joints]
                v.update(zip(joints, values, strict=True))
                volts_msgs.append((joints, values))
            if rec is not None:
                rec.step(k, t_ns, base, cmd, tracking, has_rates, out, gyro_k, volts_msgs)
            _store(tr, k, t, cmd, has_rates, tracking, out, gyro_k, v, base)
            y = gyro.step((w_ar, w_ae, w_ad))
            plant.step(v["azimuth"], v["elevation"], base, dt, base_next=base_next)
            if progress is not None and k % 1000 == 0:
                progress(k, n)
        if rec is not None:  # the base motion of step N, which the last step integrated towards
            rec.base_only(n * dt_ns, base_next)
    finally:
        if rec is not None:
            rec.close()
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
    tr.voltage[k] = (v["azimuth"], v["elevation"])
    tr.disturbance_dynamic[k] = (out.disturbance_dynamic_az, out.disturbance_dynamic_el)
    tr.disturbance_static[k] = (out.disturbance_static_az, out.disturbance_static_el)
    tr.base_omega[k] = base.omega
    tr.base_omega_dot[k] = base.omega_dot
    tr.base_linear_accel[k] = base.linear_accel
