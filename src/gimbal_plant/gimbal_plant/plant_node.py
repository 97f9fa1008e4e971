"""plant_node: integrates the two-axis gimbal (gimbal_plant.plant) and owns simulation time.

The node holds what both time modes share (parameters, the plant, its publishers and input
hygiene, the outputs of a step, /diagnostics); how time advances is one of two strategies, both
behind the common start gate (``gimbal_common.ros.lockstep.gate``: bounded, and saying every 2 s what
it waits for): ``ros.lockstep_stepping.LockstepStepping`` (the runner's mode: each step once its inputs are
in; a step without progress for ``input_timeout`` s fails the run naming the missing input, exit 1:
never a hang) and ``ros.realtime_stepping.RealtimeStepping`` (the default, as on hardware: a steady
wall-clock timer at ``control_rate``). Both apply the watchdog (``gimbal_plant.watchdog``).
"""

from __future__ import annotations

import json

from gimbal_common.compiled import note
from gimbal_common.ros import messages, ports, qos, topics, wire
from gimbal_common.ros.clocks import steady_clock
from gimbal_common.ros.errors import NodeConfigError
from gimbal_common.ros.lockstep.gate import StartGate
from gimbal_common.ros.node import GimbalNode, Status
from gimbal_common.ros.parameters import CoreParameters, declare
from gimbal_common.ros.process import exit_process, run_nodes
from gimbal_common.ros.runtime_parameters import declare_faults, declare_runtime, declare_timing
from gimbal_common.timebase import step_index, step_time

from gimbal_common import faults, protocol, timeouts
from gimbal_plant import compiled, kernels
from gimbal_plant.base import BaseSample, DisturbanceTorque
from gimbal_plant.params import PlantParams
from gimbal_plant.plant import GimbalPlant
from gimbal_plant.ros.lockstep_stepping import LockstepStepping
from gimbal_plant.ros.realtime_stepping import RealtimeStepping

INPUTS = [port.topic for port in ports.NODES["plant"].subscribes]
_VOLTAGE_OF = {joint: f"{joint} voltage" for joint in topics.JOINTS}  # what a refusal names
_NO_TORQUE = (0.0, 0.0)  # one object: GimbalPlant.torque_inputs knows it from the step's outputs


class PlantNode(GimbalNode):
    def __init__(self, name: str = "plant", **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.mode, self.dt_ns, self.dt, self.n_steps = declare_timing(self)
        self.input_timeout = declare_runtime(self, "input_timeout")
        self.startup_timeout = declare_runtime(self, "startup_timeout")
        self.await_matched = declare_runtime(self, "await_matched")
        self.await_ready = declare_runtime(self, "await_ready")
        self.voltage_joints = declare_runtime(self, "voltage_joints")
        watchdog_periods = declare_runtime(self, "watchdog_periods")  # 0: the mode's default
        self.watchdog_periods = watchdog_periods or timeouts.default_watchdog_periods(self.mode, self.dt)
        self.realtime_priority = declare_runtime(self, "realtime_priority")
        self.wake_margin_ns = declare_runtime(self, "wake_margin_us") * 1000
        self.max_input_voltage = declare_runtime(self, "max_input_voltage")
        self.max_base_rate = declare_runtime(self, "max_base_rate")
        self.max_base_accel = declare_runtime(self, "max_base_accel")
        declare_runtime(self, "executor")
        self.faults = declare_faults(self, "plant")
        # A scenario's node_kill: (node, step) the runner kills once this plant has done that step.
        self.kill = next(iter(faults.kills(self.faults, self.dt)), None)
        self.disturbance_torque = _declare_disturbance_torque(self)
        self._no_torque = self.disturbance_torque.is_zero  # fixed while the node runs
        self.cfg = CoreParameters.of(self, PlantParams, fixed="plant")
        self.plant = GimbalPlant(self.cfg.value)
        self.flexible = self.plant.params.flexible  # the plant's parameters are fixed while it runs
        note(compiled.BUILD, self.get_logger().info, "the plant's kernels")
        try:  # hard stops too stiff for the control period: refused before the first step
            self.plant.substep_length(self.dt)
        except ValueError as exc:
            raise NodeConfigError(f"{name}: {exc}") from None

        self.pub_clock = self.counted_publisher(messages.Clock, topics.CLOCK, qos.CLOCK)
        self.pub_joints = self.counted_publisher(messages.JointState, topics.JOINT_STATES, qos.LOOP)
        self.pub_rate = self.counted_publisher(messages.Vector3Stamped, topics.LOS_RATE, qos.LOOP)
        self.pub_angle = self.counted_publisher(messages.Vector3Stamped, topics.LOS_ANGLE, qos.LOOP)
        self.pub_dist = self.counted_publisher(messages.JointState, topics.DISTURBANCE, qos.LOOP)
        self.pub_current = self.counted_publisher(messages.JointState, topics.MOTOR_CURRENT, qos.LOOP)
        reader = qos.loop_reader(self.mode)  # realtime: the latest samples, not a backlog
        self.wire_subscription(messages.TwistStamped, topics.BASE_TWIST, self._on_twist, reader)
        self.wire_subscription(messages.AccelStamped, topics.BASE_ACCEL, self._on_accel, reader)
        self.wire_subscription(messages.JointState, topics.MOTOR_VOLTAGE, self._on_voltage, reader)

        self.k = 0
        self.published = 0
        self.done = False
        self.base = BaseSample.still()
        self.voltage = {j: 0.0 for j in topics.JOINTS}
        self.clock_sent = False  # /clock t_k goes out once per step, with or before its outputs
        start_gate = declare_runtime(self, "start_gate", default=self.mode == "lockstep")
        self.gate = (
            StartGate(self, self.await_matched, self.await_ready, INPUTS, self.startup_timeout)
            if start_gate
            else None
        )
        stepping = LockstepStepping if self.mode == "lockstep" else RealtimeStepping
        self.clock_mode: LockstepStepping | RealtimeStepping = stepping(self)
        self.setup_diagnostics(
            self.mode, self.dt_ns, self._status, stamp_ns=lambda: self.k * self.dt_ns, clock=steady_clock()
        )
        self.clock_mode.begin()

    # ---------------------------------------------------------------- inputs
    def _on_twist(self, msg: tuple) -> None:  # (t_ns, linear xyz, angular xyz): wire
        w = msg[4:7]
        ok = self.guard.accept(topics.BASE_TWIST, w, self.max_base_rate, "base rate")
        self.clock_mode.on_base(msg[0], "twist", w if ok else self.base.omega)  # refused: hold

    def _on_accel(self, msg: tuple) -> None:  # (t_ns, linear xyz, angular xyz): wire
        wd, lin = msg[4:7], msg[1:4]
        ok = self.guard.accept(topics.BASE_ACCEL, wd + lin, self.max_base_accel, "base acceleration")
        held = (self.base.omega_dot, self.base.linear_accel)
        self.clock_mode.on_base(msg[0], "accel", (wd, lin) if ok else held)

    def _on_voltage(self, msg: tuple) -> None:  # (t_ns, names, position, velocity, effort): wire
        t_ns, names, _position, _velocity, effort = msg
        if not names and not effort:  # no command for this step (a controller skipping it)
            self.clock_mode.on_voltage(step_index(t_ns, self.dt_ns), list(self.voltage_joints), [])
            return
        if len(names) != len(effort):
            self.guard.refuse(topics.MOTOR_VOLTAGE, "name and effort lengths differ")
            return
        received, accepted = [], []
        for joint, volts in zip(names, effort, strict=True):
            if joint not in self.voltage:
                self.guard.refused[topics.MOTOR_VOLTAGE] += 1
                continue
            if self.guard.accept(topics.MOTOR_VOLTAGE, (volts,), self.max_input_voltage, _VOLTAGE_OF[joint]):
                self.voltage[joint] = float(volts)
                accepted.append(joint)
            received.append(joint)  # a refused value holds the last good one
        self.clock_mode.on_voltage(step_index(t_ns, self.dt_ns), received, accepted)

    # -------------------------------------------------------------- outputs
    def publish_outputs(self, base: BaseSample) -> None:
        """Step k's outputs: first what the controller waits for (the loop's critical path), then
        /clock t_k if it is still due, then what only recorders read."""
        t_ns = self.k * self.dt_ns
        if self.faults:  # stuck rotors are held from the step they stick at (GimbalPlant.hold_stuck)
            self.plant.hold_stuck(self.fault_row())
        o, k = self.plant.output_row(base, self.torque()), kernels  # gimbal_plant.plant.outputs_of's fields
        position, velocity = (o[k.O_ETA], o[k.O_EPS]), (o[k.O_ETA_D], o[k.O_EPS_D])
        effort = (o[k.O_TM_AZ], o[k.O_TM_EL])
        if self.flexible:  # a structural mode: the motor side too (topics.MOTOR_JOINTS)
            position, velocity = (
                position + (o[k.O_R_AZ], o[k.O_R_EL]),
                velocity + (o[k.O_R_AZ_D], o[k.O_R_EL_D]),
            )
            effort = effort + (o[k.O_TSH_AZ], o[k.O_TSH_EL])
        self.pub_joints.publish_wired(wire.joint_states_wired(t_ns, position, velocity, effort))
        self.pub_rate.publish_wired(wire.los_rate_wired(t_ns, (o[k.O_W_AR], o[k.O_W_AE], o[k.O_W_AD])))
        self.publish_clock_once()
        self.pub_angle.publish_wired(wire.los_command_wired(t_ns, o[k.O_LOS_E], o[k.O_LOS_D]))
        self.pub_dist.publish(wire.disturbance(t_ns, o[k.O_TD_AZ], o[k.O_TD_EL], o[k.O_TS_AZ], o[k.O_TS_EL]))
        self.pub_current.publish(wire.motor_current(t_ns, (o[k.O_I_AZ], o[k.O_I_EL])))
        self.published += 1

    def torque(self) -> tuple[float, float]:
        """The external disturbance torques of step k (azimuth, elevation; N m), held over it."""
        if self._no_torque:
            return _NO_TORQUE
        return self.disturbance_torque.sample(step_time(self.k, self.dt))

    def fault_row(self) -> tuple[float, ...] | None:
        """The fault row of step k (gimbal_common.faults), None without faults."""
        return self.fault_row_at(self.k) if self.faults else None

    def publish_clock_once(self) -> None:
        if not self.clock_sent:
            self.pub_clock.publish_wired(wire.clock_wired(self.k * self.dt_ns))
            self.clock_sent = True

    def next_step(self) -> None:
        self.k += 1
        self.clock_sent = False

    def kill_due(self) -> bool:
        """After integrating step k: if k is the node_kill's step, report it (``protocol.Kill``)
        so the runner kills the node at this simulated step, whatever the machine's speed; True
        when a runner took the report (a lockstep plant then holds: time stops at the kill)."""
        if self.kill is None or self.k < self.kill[1]:
            return False
        node, step = self.kill
        self.kill = None
        if protocol.channel() is None:  # started by hand: nobody to carry the kill out
            self.get_logger().warning(f"node_kill of {node} at step {step}: no runner to kill it; going on")
            return False
        protocol.emit(protocol.Kill(node, step))
        return True

    def finish_run(self) -> None:
        """The last step is done: a last /diagnostics ("run complete")."""
        self.done = True
        self.publish_diagnostics(self.k * self.dt_ns)

    def _status(self) -> Status:
        values: dict[str, object] = {"step": self.k, "sim_time_s": f"{self.k * self.dt:.6f}"}
        values["published_steps"] = self.published
        # seconds at the voltage limit, in current foldback, past the travel (GimbalPlant.limit_steps)
        values.update({k: f"{v:.3f}" for k, v in self.plant.limit_steps.seconds(self.dt).items()})
        values.update(self.clock_mode.diagnostic_values())
        level, text, values = self.refusal_status(values)
        level, text = self.clock_mode.status(level, text)
        level, text, values = self.fault_status(level, text, values)
        return level, "run complete" if self.done else text, values

    def finish(self) -> None:
        self.clock_mode.finish()


def _declare_disturbance_torque(node: PlantNode) -> DisturbanceTorque:
    """The ``disturbance_torque`` parameter: the JSON the runner passes from a scenario's
    ``disturbance_torque:`` (gimbal_plant.base.DisturbanceTorque spec, SI); "" = none."""
    text = declare(
        node, "disturbance_torque", "", "JSON external disturbance torques per joint, N m (a scenario's"
        " disturbance_torque:); empty = none",
    )  # fmt: skip
    try:
        return DisturbanceTorque.from_spec(json.loads(text) if text.strip() else None)
    except (ValueError, TypeError, KeyError) as exc:
        raise NodeConfigError(f"{node.get_name()}: parameter disturbance_torque: {exc}") from None


def main(argv: list[str] | None = None) -> None:
    exit_process(run_nodes([PlantNode], argv))


if __name__ == "__main__":
    main()
