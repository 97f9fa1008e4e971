"""plant_node's lockstep time: step k's outputs go out once base(k) is in; step k is integrated
over [t_k, t_k+1] once every served joint's voltage(k) and base(k+1) are in, with those voltages
held (docs/architecture.md). The start gate and the supervisor are the common ones
(gimbal_common.ros.lockstep)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from gimbal_common.ros import topics
from gimbal_common.ros.errors import NodeConfigError
from gimbal_common.ros.lockstep.join import StepJoin
from gimbal_common.ros.lockstep.supervisor import LockstepSupervisor
from gimbal_common.timebase import step_index

from gimbal_common import protocol
from gimbal_plant.base import BaseSample
from gimbal_plant.watchdog import Watchdog

if TYPE_CHECKING:
    from gimbal_plant.plant_node import PlantNode


class LockstepStepping:
    """Time advances when the inputs of a step are in (the start gate and the supervisor are the
    common ones)."""

    def __init__(self, node: PlantNode) -> None:
        self.node = node
        self.base_join = StepJoin(frozenset({"twist", "accel"}))
        self.volt_key = {j: f"v:{j}" for j in topics.JOINTS}  # a joint's voltage in the join
        self.volt_join = StepJoin(frozenset(self.volt_key[j] for j in node.voltage_joints))
        self.outputs_sent = False
        self.step_base: BaseSample | None = None
        # a controller skipping steps, refused voltages: 0 V past watchdog_periods steps, by step
        self.watchdog = Watchdog(node.voltage_joints, node.watchdog_periods)
        if node.gate is None:
            raise NodeConfigError(f"{node.get_name()}: lockstep needs the start gate (start_gate: true)")
        self.supervisor = LockstepSupervisor(
            node,
            node.gate,
            n_steps=node.n_steps,
            dt_ns=node.dt_ns,
            input_timeout=node.input_timeout,
            step=lambda: node.k,
            start=self._start,
            waiting_for=self._waiting_for,
        )

    def begin(self) -> None:
        self.supervisor.begin()

    def _start(self) -> None:
        self.node.k = 0
        self.outputs_sent = False
        self.node.clock_sent = False
        self.advance()

    def on_base(self, t_ns: int, key: str, value) -> None:
        k = step_index(t_ns, self.node.dt_ns)
        self.base_join.add(k, key, value)
        if k in (self.node.k, self.node.k + 1):  # step k's own base motion, or the next step's (secant)
            self.advance()

    def on_voltage(self, k: int, received: list[str], accepted: list[str]) -> None:
        self.watchdog.feed(accepted, k)  # only a good value feeds the watchdog
        for joint in received:
            self.volt_join.add(k, self.volt_key[joint], self.node.voltage[joint])
        if k == self.node.k:
            self.advance()

    def advance(self) -> None:
        """Do whatever step k's inputs now allow (outputs, then integration); loop into later steps."""
        node, sup = self.node, self.supervisor
        while sup.started and not node.done and not sup.held:
            if not self.outputs_sent:
                joined = self.base_join.take(node.k)
                if joined is None:  # the base-motion node publishes base(k) on /clock t_(k-L)
                    node.publish_clock_once()
                    return
                self.step_base = _base_sample(joined)
                node.base = self.step_base
                node.publish_outputs(self.step_base)
                self.outputs_sent = True
                sup.progressed()
                node.diagnostics_tick(node.k)
            # The base motion of step k+1 (published one step ahead) makes the base rate within
            # the step the secant to the next sample: continuous across steps (docs/model.md).
            upcoming = self.base_join.pending.get(node.k + 1)
            if upcoming is None or not self.base_join.required.issubset(upcoming):
                return
            volts = self.volt_join.take(node.k)
            if volts is None:
                return
            if self.watchdog.check(node.k):
                node.publish_diagnostics(node.k * node.dt_ns)
            v_az, v_el = self.watchdog.voltages(volts.get("v:azimuth", 0.0), volts.get("v:elevation", 0.0))
            node.plant.step(
                v_az,
                v_el,
                self.step_base,
                node.dt,
                base_next=_base_sample(upcoming),
                fault=node.fault_row(),
                torque=node.torque(),
            )
            sup.progressed()
            if node.kill_due():
                sup.hold()  # the runner kills the node and stops the graph (it bounds the hold)
                return
            if node.n_steps and node.k + 1 >= node.n_steps:
                node.finish_run()
                sup.done()
                node.run_done()
                return
            node.next_step()
            self.outputs_sent = False

    def _waiting_for(self) -> list[tuple[str, str]]:
        """(topic, what) the current step still lacks."""
        k = self.node.k
        base_topics = (("twist", topics.BASE_TWIST), ("accel", topics.BASE_ACCEL))
        if not self.outputs_sent:
            keys = self.base_join.missing(k)
            return [(topic, topic) for key, topic in base_topics if key in keys]
        missing = [
            (topics.MOTOR_VOLTAGE, f"{topics.MOTOR_VOLTAGE} ({key[2:]})") for key in self.volt_join.missing(k)
        ]
        ahead = self.base_join.missing(k + 1)
        missing += [(topic, f"{topic} (step {k + 1})") for key, topic in base_topics if key in ahead]
        return missing

    def diagnostic_values(self) -> dict[str, object]:
        return self.watchdog.diagnostic_values()

    def status(self, level: str, text: str) -> tuple[str, str]:
        return self.watchdog.status(level, text)

    def finish(self) -> None:
        node = self.node
        if not node.done and node.exit_code == 0 and node.n_steps:
            protocol.emit(protocol.Interrupted(node.k, node.n_steps))


def _base_sample(joined: dict) -> BaseSample:
    omega_dot, linear = joined["accel"]
    return BaseSample(tuple(joined["twist"]), tuple(omega_dot), tuple(linear))
