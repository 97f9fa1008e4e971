"""controller_node: the traditional or cascade stabilization loop(s), optionally inside the tracking loop.

Inputs: /gimbal/gyro (outer loop), /gimbal/joint_states and /gimbal/los_rate (the cascade inner
loop's rate pick-off, gimbal_sensors.pickoff, applied here with no delay as a drive's front end is),
/gimbal/cmd/los_rate (stabilization) or /gimbal/cmd/los_angle with /gimbal/los_angle (tracking: the
unity angle receiver). Output: /gimbal/motor/voltage (JointState, effort = V) for the served joints.

Lockstep: computes voltage(k) once every input of step k is in. Realtime: by default (``trigger:
sample``) it answers each plant sample as soon as the plant's outputs of that sample are in, with
the latest gyro and command, as a drive synchronized to its encoder does, so the voltage is applied
at the plant's next tick with no added delay; ``trigger: timer`` runs on its own clock instead,
which adds up to two samples of delay and destabilizes the cascade's fast inner loop at 1 kHz
(docs/architecture.md). In realtime, when no gyro sample has arrived for ``gyro_timeout_periods``
periods of the plant's samples (simulation time: a late plant ages nothing, a silent gyro a period
per plant sample) and of the steady clock (a burst of plant samples catching up after late ticks
ages nothing; ``hygiene.StalenessWatch``), the controller skips the sample rather than integrate
an old error (its PIs would wind up while the gyro is silent), publishes nothing (the plant holds
the last voltage, then its watchdog applies 0 V) and reports it on /diagnostics. In lockstep the
same rule holds by steps under a ``gyro_dropout`` fault: the steps without a gyro sample run on the
last one, until it is more than ``gyro_timeout_periods`` steps old; then each step is skipped
(integrators held) and answered with an empty voltage message (no command: the plant holds, then its
watchdog applies 0 V), as the engine models it (gimbal_ws.engine.steploop). Gains and loop filters
change at run time (``ros2 param set``, bumpless); structural parameters (structure, loop_mode,
channels, feedback) are fixed while the node runs.
"""

from __future__ import annotations

import math
import time

from gimbal_common.compiled import note
from gimbal_common.ros import messages, ports, qos, topics, wire
from gimbal_common.ros.errors import NodeConfigError
from gimbal_common.ros.hygiene import StalenessWatch
from gimbal_common.ros.lockstep.announce import announce_ready_when_matched
from gimbal_common.ros.lockstep.follower import StepFollower
from gimbal_common.ros.lockstep.join import StepJoin
from gimbal_common.ros.node import GimbalNode, Status
from gimbal_common.ros.parameters import CoreParameters
from gimbal_common.ros.process import exit_process, run_nodes
from gimbal_common.ros.runtime_parameters import declare_faults, declare_runtime, declare_timing
from gimbal_common.timebase import step_index
from gimbal_sensors.kernels import motor_side_rates

from gimbal_common import faults
from gimbal_control import compiled
from gimbal_control.controller import GimbalController
from gimbal_control.inputs import ControllerInputs, outer_axis_rate
from gimbal_control.params import ROS_NAMES, ControllerParams
from gimbal_sensors import compiled as sensor_kernels

RUNTIME_TUNABLE = ("elevation.", "azimuth.", "tracking.")
CORE_RENAME = ROS_NAMES  # the node's own ``mode`` is realtime/lockstep (DESIGN.md)


class ControllerNode(GimbalNode):
    def __init__(self, name: str = "controller", **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.mode, self.dt_ns, self.dt, self.n_steps = declare_timing(self)
        self.lockstep = self.mode == "lockstep"
        self.follow_plant_clock(self.mode)  # realtime: the plant's /clock, unless use_sim_time is given
        self.seed = declare_runtime(self, "seed")
        self.max_rate = declare_runtime(self, "max_input_rate")
        self.max_angle = declare_runtime(self, "max_input_angle")
        self.gyro_timeout_periods = declare_runtime(self, "gyro_timeout_periods")
        declare_runtime(self, "executor")
        realtime_priority = declare_runtime(self, "realtime_priority")
        self.faults = declare_faults(self, "controller")
        self.await_matched = declare_runtime(self, "await_matched")
        self.cfg = CoreParameters.of(self, ControllerParams, on_change=self._on_params, rename=CORE_RENAME)
        p = self.cfg.value
        try:
            self.controller = GimbalController(p, self.dt)
        except ValueError as exc:  # a loop filter the control rate cannot run
            raise NodeConfigError(f"{name}: parameter {exc}") from None
        self.pickoff = self.controller.make_pickoff(self.seed)
        note(compiled.BUILD, self.get_logger().info, "the controller's kernels")
        note(sensor_kernels.BUILD, self.get_logger().info, "the gyro's and the pick-off's kernels")
        self.joints = [j for j in topics.JOINTS if j in p.served()]
        self.inputs = ControllerInputs()
        self.tracking = p.mode == "tracking"
        self.join = StepJoin(ports.join_keys("controller", ports.Shape(tracking=self.tracking)))
        self.steps = StepFollower(self, self.n_steps, self.join.missing)  # lockstep
        self.gyro_watch = StalenessWatch(
            self,
            "gyro sample",
            self.gyro_timeout_periods,
            self.dt_ns,
            "skipping this sample, holding the integrators",
        )
        self.sample_ns: int | None = None  # realtime: stamp of the last plant sample that came in
        self.held_gyro = (0.0, 0.0, 0.0)  # lockstep: the last gyro sample, and its step
        self.held_gyro_k = -(10**9)

        self.pub = self.counted_publisher(messages.JointState, topics.MOTOR_VOLTAGE, qos.LOOP)
        sub = self.wire_subscription
        reader = qos.loop_reader(self.mode)  # realtime: the latest samples, not a backlog
        sub(messages.Imu, topics.GYRO, self._on_gyro, reader)
        sub(messages.JointState, topics.JOINT_STATES, self._on_joints, reader)
        sub(messages.Vector3Stamped, topics.LOS_RATE, self._on_los_rate, reader)
        if self.tracking:
            sub(messages.Vector3Stamped, topics.CMD_LOS_ANGLE, self._on_angle_cmd, reader)
            sub(messages.Vector3Stamped, topics.LOS_ANGLE, self._on_los_angle, reader)
        else:
            sub(messages.Vector3Stamped, topics.CMD_LOS_RATE, self._on_rate_cmd, reader)
        self.trigger = declare_runtime(self, "trigger")
        # Plant outputs of one sample, joined by stamp (realtime, trigger 'sample').
        self.plant_keys = frozenset({"joints", "los_rate"} | ({"los_angle"} if self.tracking else set()))
        self.sample_join = StepJoin(self.plant_keys)
        if self.mode == "realtime" and self.trigger == "timer":
            self.create_timer(self.dt, self._on_timer)
        self.setup_diagnostics(self.mode, self.dt_ns, self._status)
        announce_ready_when_matched(self, self.await_matched)  # the plant's start gate
        if self.mode == "realtime":
            self.enter_realtime(realtime_priority)

    # ------------------------------------------------------------ parameters
    def _on_params(self, value: ControllerParams, changed: set[str]) -> str | None:
        fixed = sorted(k for k in changed if not k.startswith(RUNTIME_TUNABLE))
        if fixed:
            return (
                f"{', '.join(fixed)}: fixed while the node runs (only gains, filters, tracking.* change live)"
            )
        try:
            self.controller.check_filters(value)
        except ValueError as exc:
            return str(exc)
        for ch in self.controller.loops:
            g = value.gains(ch)
            inner = (g.inner.kp, g.inner.ki) if self.controller.loops[ch].inner is not None else None
            self.controller.set_gains(ch, outer=(g.outer.kp, g.outer.ki), inner=inner)
            self.controller.set_filters(ch, g.notch, g.lowpass)
        if self.controller.tracking is not None:
            self.controller.set_tracking_time_constant(value.tracking.time_constant)
        self.get_logger().info(f"gains and filters updated: {', '.join(sorted(changed))}")
        return None

    # ---------------------------------------------------------------- inputs
    def _input(self, t_ns: int, key: str, topic: str, values: tuple, limit, what: str) -> None:
        accepted = self.guard.accept(topic, values, limit, what)
        held = self.inputs.set(key, values) if accepted else self.inputs.latest.get(key)
        if self.lockstep:
            k = step_index(t_ns, self.dt_ns)
            self.join.add(k, key, held if held is not None else (0.0,) * len(values))
            if self.faults and faults.fault_row(self.faults, k, self.dt)[faults.F_GYRO_DROP] != 0.0:
                self.join.add(k, "gyro", None)  # no sample comes for step k (gyro_dropout)
            if k == self.steps.k:
                self._lockstep_step()
            return
        if self.mode == "realtime":
            # The gyro's age in plant samples: the stamp of the newest one seen (StalenessWatch).
            if key in self.plant_keys:
                self.sample_ns = t_ns
            elif key == "gyro" and accepted and self.sample_ns is not None:
                self.gyro_watch.arrived(self.sample_ns, time.monotonic_ns())
            if self.trigger == "sample" and key in self.plant_keys and self.inputs.get(key) is not None:
                self.sample_join.add(t_ns, key, self.inputs.get(key))
                joined = self.sample_join.take(t_ns)
                if joined is not None:
                    self.sample_join.pending = {t: v for t, v in self.sample_join.pending.items() if t > t_ns}
                    x = self.inputs.snapshot() or {}
                    if all(k in x for k in self.join.required) and self._gyro_fresh():
                        self._compute(t_ns, {**x, **joined})
                    self.diagnostics_after_step()
            return

    # Each callback gets the tuple gimbal_common.ros.wire decodes: (t_ns, fields...).
    def _on_gyro(self, msg: tuple) -> None:  # Imu: (t_ns, angular velocity xyz)
        self._input(msg[0], "gyro", topics.GYRO, msg[1:4], self.max_rate, "gyro rate")

    def _on_joints(self, msg: tuple) -> None:  # JointState: (t_ns, names, position, velocity, effort)
        t_ns, _names, position, velocity, _effort = msg
        if len(position) < 2 or len(velocity) < 2:
            self.guard.refuse(topics.JOINT_STATES, "fewer than two joint positions or velocities")
            return
        values = (position[0], position[1], velocity[0], velocity[1])
        # Positions only need to be finite: the azimuth turns continuously.
        limits = (math.inf, math.inf, self.max_rate, self.max_rate)
        if len(velocity) >= 4:  # a structural mode: the motor side's rates (topics.MOTOR_JOINTS)
            values, limits = values + (velocity[2], velocity[3]), limits + (self.max_rate, self.max_rate)
        self._input(t_ns, "joints", topics.JOINT_STATES, values, limits, "joint state")

    def _on_los_rate(self, msg: tuple) -> None:  # Vector3Stamped: (t_ns, x, y, z)
        self._input(msg[0], "los_rate", topics.LOS_RATE, msg[1:4], self.max_rate, "LOS rate")

    def _on_rate_cmd(self, msg: tuple) -> None:
        self._input(msg[0], "rate_cmd", topics.CMD_LOS_RATE, msg[2:4], self.max_rate, "rate command")

    def _on_angle_cmd(self, msg: tuple) -> None:
        self._input(msg[0], "angle_cmd", topics.CMD_LOS_ANGLE, msg[2:4], self.max_angle, "angle command")

    def _on_los_angle(self, msg: tuple) -> None:
        self._input(msg[0], "los_angle", topics.LOS_ANGLE, msg[2:4], 1e6, "LOS angle")

    # --------------------------------------------------------------- compute
    def _compute(self, t_ns: int, x: dict, skip: bool = False) -> None:
        """Step the controller on step t_ns's inputs x and publish its voltages; ``skip`` (lockstep,
        a stale gyro): only the pick-off's draws go (as the engine's) and an empty voltage message
        says that no command comes for this step."""
        eta, eps, eta_d, eps_d, *motor = x["joints"]
        w_ar, w_ae, w_ad = x["los_rate"]
        rates = (eta_d, eps_d, outer_axis_rate(eps, w_ar, w_ad), w_ae)
        if motor:  # the pick-off sits on the motor side of a structural mode
            rates = motor_side_rates(*rates, *motor)
        pick_az, pick_el = self.pickoff.measure(*rates)
        if self.faults:  # a failed pick-off reads 0 (its noise is still drawn, as in the engine)
            row = self.fault_row_at(step_index(t_ns, self.dt_ns))
            if row[faults.F_PICKOFF_FAIL] != 0.0:
                pick_az = pick_el = 0.0
        if skip:
            self.pub.publish_wired(wire.motor_voltage_wired(t_ns, [], []))
            return
        rate_el, rate_az = x.get("rate_cmd", (math.nan, math.nan))
        angle_el, angle_az = x.get("angle_cmd", (math.nan, math.nan))
        los_el, los_az = x.get("los_angle", (math.nan, math.nan))
        v_az, v_el = self.controller.step(
            rate_el, rate_az, angle_el, angle_az, x["gyro"], pick_az, pick_el, los_el, los_az
        )
        volts = {"azimuth": v_az, "elevation": v_el}
        self.pub.publish_wired(wire.motor_voltage_wired(t_ns, self.joints, [volts[j] for j in self.joints]))

    def _lockstep_step(self) -> None:
        while (x := self.join.take(k := self.steps.k)) is not None:
            self.steps.begin(k)
            if x["gyro"] is None:  # a step without a gyro sample runs on the last one, while fresh
                x["gyro"] = self.held_gyro
            else:
                self.held_gyro, self.held_gyro_k = x["gyro"], k
            fresh = self.gyro_watch.judge((k - self.held_gyro_k) * self.dt_ns)
            self._compute(k * self.dt_ns, x, skip=not fresh)
            self.steps.end(k)

    def _gyro_fresh(self) -> bool:
        """Realtime: whether the latest gyro sample is within ``gyro_timeout_periods`` of the newest
        plant sample (simulation time: a late plant ages nothing) or of the steady clock (a burst
        of plant samples catching up ages nothing: ``StalenessWatch``)."""
        return self.sample_ns is None or self.gyro_watch.fresh(self.sample_ns, time.monotonic_ns())

    def _on_timer(self) -> None:
        x = self.inputs.snapshot()
        if x is None or not all(key in x for key in self.join.required):
            return  # not every input has arrived yet
        if self._gyro_fresh():
            self._compute(self.get_clock().now().nanoseconds, x)
        self.diagnostics_after_step()

    def finish(self) -> None:
        self.gyro_watch.close()
        if self.mode == "lockstep":
            self.steps.finish()

    def _status(self) -> Status:
        values: dict[str, object] = {"structure": self.cfg.value.structure, "mode": self.cfg.value.mode}
        if self.mode == "realtime" or self.faults:
            values["stale_gyro_samples"] = self.gyro_watch.stale_samples
        level, text, values = self.refusal_status(values)
        if self.gyro_watch.stale_now:
            level, text = "WARN", "gyro stale: skipping samples"
        return self.fault_status(level, text, values)


def main(argv: list[str] | None = None) -> None:
    exit_process(run_nodes([ControllerNode], argv))


if __name__ == "__main__":
    main()
