"""plant_node: integrates the two-axis gimbal (gimbal_plant.plant) and owns simulation time.

Lockstep (the runner's mode): publish /clock(t_k); once base(k) is in, publish the plant outputs of
step k; once every served joint's voltage(k) is in, integrate [t_k, t_k+1] with those voltages held
and go on with k+1 (docs/architecture.md). A missing input is reported by topic and by the node that
should send it after ``input_timeout`` seconds, and the node exits 1: never a hang.

Realtime (the default, as on hardware): a steady wall-clock timer at ``control_rate``; each tick
integrates one period with the latest voltage and base motion and publishes the new outputs and
/clock. The watchdog applies 0 V when no voltage arrived for ``watchdog_periods`` periods.
"""

from __future__ import annotations

import time
from collections import deque

from gimbal_common.ros import messages, ports, qos, topics, wire
from gimbal_common.ros.lockstep import AUTO, StepJoin, parse_ready, step_index
from gimbal_common.ros.parameters import CoreParameters, declare, declare_timing
from gimbal_common.ros.ports import DIAG_PERIOD_S
from gimbal_common.ros.runtime import GimbalNode, NodeConfigError, exit_process, run_nodes
from gimbal_common.ros.scheduling import set_fifo_priority
from rclpy.clock import Clock, ClockType

from gimbal_common import protocol
from gimbal_plant.base import BaseSample
from gimbal_plant.params import PlantParams
from gimbal_plant.plant import GimbalPlant

INPUTS = [port.topic for port in ports.NODES["plant"].subscribes]
WAIT_REPORT_S = 2.0  # the start gate says what it waits for this often
JITTER_WINDOW = 10_000  # realtime ticks kept for the period-jitter percentiles


class PlantNode(GimbalNode):
    def __init__(self, name: str = "plant", **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.mode, self.dt_ns, self.dt, self.n_steps = declare_timing(
            self,
            "realtime (wall-clock timer) or lockstep (runner)",
            rate_help="control / publication rate, Hz",
        )
        self.input_timeout = declare(self, "input_timeout", 5.0, "lockstep: s to wait for a step's inputs")
        self.startup_timeout = declare(self, "startup_timeout", 30.0, "lockstep: s to wait for the graph")
        self.await_matched = declare(
            self,
            "await_matched",
            [AUTO],
            "start gate: 'topic=count' matched subscriptions to start; [auto] = every announced reader",
        )
        self.await_ready = declare(
            self,
            "await_ready",
            [AUTO],
            "start gate: nodes that must have announced; [auto] = every publisher of what the graph reads",
        )
        self.voltage_joints = declare(
            self, "voltage_joints", list(topics.JOINTS), "joints whose voltage each step waits for"
        )
        self.watchdog_periods = declare(
            self, "watchdog_periods", 20, "realtime: periods without voltage -> 0 V"
        )
        self.realtime_priority = declare(
            self, "realtime_priority", 0, "realtime: SCHED_FIFO priority 1..99 for this process; 0 = normal"
        )
        if (
            isinstance(self.realtime_priority, bool)
            or not isinstance(self.realtime_priority, int)
            or not (0 <= self.realtime_priority <= 99)
        ):
            raise NodeConfigError(
                f"{name}: parameter realtime_priority must be an integer 0..99,"
                f" got {self.realtime_priority!r}"
            )
        self.priority_status = "normal (realtime_priority 0)"
        self.max_input_voltage = declare(self, "max_input_voltage", 100.0, "refuse |voltage| above this, V")
        self.max_base_rate = declare(self, "max_base_rate", 50.0, "refuse |base rate| above this, rad/s")
        self.max_base_accel = declare(self, "max_base_accel", 1.0e6, "refuse |base accel| above this")
        self.diag_period = DIAG_PERIOD_S  # /diagnostics period, as every node's (simulation time in lockstep)
        declare(self, "executor", "events", "events or single_threaded")
        self.cfg = CoreParameters(
            self,
            "",
            PlantParams().to_flat(),
            lambda d: PlantParams.from_flat(d, source=f"{name} parameters"),
            on_change=lambda _v, _c: (
                "plant parameters are fixed while the node runs; restart it to change them"
            ),
        )
        self.plant = GimbalPlant(self.cfg.value)

        self.pub_clock = self.counted_publisher(messages.Clock, topics.CLOCK, qos.CLOCK)
        self.pub_joints = self.counted_publisher(messages.JointState, topics.JOINT_STATES, qos.LOOP)
        self.pub_rate = self.counted_publisher(messages.Vector3Stamped, topics.LOS_RATE, qos.LOOP)
        self.pub_angle = self.counted_publisher(messages.Vector3Stamped, topics.LOS_ANGLE, qos.LOOP)
        self.pub_dist = self.counted_publisher(messages.JointState, topics.DISTURBANCE, qos.LOOP)
        self.pub_current = self.counted_publisher(messages.JointState, topics.MOTOR_CURRENT, qos.LOOP)
        self.pub_diag = self.counted_publisher(messages.DiagnosticArray, topics.DIAGNOSTICS, qos.DIAGNOSTICS)
        self.wire_subscription(messages.TwistStamped, topics.BASE_TWIST, self._on_twist, qos.LOOP)
        self.wire_subscription(messages.AccelStamped, topics.BASE_ACCEL, self._on_accel, qos.LOOP)
        self.wire_subscription(messages.JointState, topics.MOTOR_VOLTAGE, self._on_voltage, qos.LOOP)

        self.k = 0
        self.published = 0
        self.base = BaseSample.still()
        self.voltage = {j: 0.0 for j in topics.JOINTS}
        self.base_join = StepJoin(frozenset({"twist", "accel"}))
        self.volt_join = StepJoin(frozenset(f"v:{j}" for j in self.voltage_joints))
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.last_progress = time.monotonic()
        self.started = False
        self.done = False
        self.outputs_sent = False
        self.clock_sent = False  # /clock t_k goes out once per step, with or before its outputs
        self.step_base: BaseSample | None = None
        self.gate_since = time.monotonic()
        self.last_wait_report = self.gate_since  # the first report after WAIT_REPORT_S
        self.start_gate = declare(
            self, "start_gate", self.mode == "lockstep", "wait for await_ready/await_matched before step 0"
        )
        if self.start_gate:
            from std_msgs.msg import String

            self.ready: dict[str, tuple[str, ...]] = {}  # announced node -> the topics it reads
            self.create_subscription(String, topics.LOCKSTEP_READY, self._on_ready, qos.READY)
        if self.mode == "lockstep":
            self.create_timer(0.05, self._lockstep_supervise, clock=self.steady)
            self.diag_every = max(1, round(self.diag_period / self.dt))
            self.start_wall = time.monotonic()
            self.last_print = 0.0
        else:
            # Per joint: the last step with an accepted voltage (a refused one is no command).
            self.last_voltage_step = {j: -(10**9) for j in self.voltage_joints}
            self.starved: tuple[str, ...] = ()
            self.ticks = 0
            self.last_progress_ns = 0
            self.rt_wall_s: float | None = None  # wall time of a bounded run's n_steps ticks
            self.overruns = 0  # ticks more than one period after the previous one
            self.tick_jitter_ns: deque[int] = deque(maxlen=JITTER_WINDOW)
            self.last_tick_ns = 0
            self.rt_start = time.monotonic()
            self.create_timer(self.diag_period, self._publish_diag, clock=self.steady)
            if self.start_gate:  # the runner's realtime runs: start once the graph is up
                self.gate_timer = self.create_timer(0.05, self._realtime_gate, clock=self.steady)
            else:
                self._realtime_start()

    def _realtime_start(self) -> None:
        if self.realtime_priority:
            # Every thread of the process now; threads started later (the executor's) inherit it.
            refused = set_fifo_priority(self.realtime_priority)
            if refused:
                self.priority_status = f"normal: SCHED_FIFO {self.realtime_priority} refused, {refused}"
                self.get_logger().warn(
                    f"realtime_priority {self.realtime_priority}: {refused}; running at normal priority"
                )
            else:
                self.priority_status = f"SCHED_FIFO {self.realtime_priority}"
                self.get_logger().info(f"running at SCHED_FIFO priority {self.realtime_priority}")
        self.rt_start = time.monotonic()
        self.create_timer(self.dt, self._realtime_tick, clock=self.steady)
        self._publish_outputs(self.base)

    def _realtime_gate(self) -> None:
        lacking = self._graph_ready()
        if not lacking:
            self.gate_timer.cancel()
            self._realtime_start()
        elif self._waited(lacking) > self.startup_timeout:  # a bounded wait, as in lockstep
            self.gate_timer.cancel()
            self._fail(f"graph incomplete after {self.startup_timeout:.1f} s: " + "; ".join(lacking))

    def _waited(self, lacking: list[str]) -> float:
        """Seconds spent waiting at the start gate; every WAIT_REPORT_S says what for (a graph
        started by hand shows what is missing: which node has not announced, which topic lacks
        subscribers)."""
        now = time.monotonic()
        if now - self.last_wait_report >= WAIT_REPORT_S:
            self.last_wait_report = now
            self.get_logger().info("waiting to start: " + "; ".join(lacking))
        return now - self.gate_since

    # ---------------------------------------------------------------- inputs
    def _on_twist(self, msg: tuple) -> None:  # (t_ns, linear xyz, angular xyz): wire
        w = msg[4:7]
        ok = self.guard.accept(topics.BASE_TWIST, w, self.max_base_rate, "base rate")
        self._base_input(msg[0], "twist", w if ok else None)

    def _on_accel(self, msg: tuple) -> None:  # (t_ns, linear xyz, angular xyz): wire
        wd, lin = msg[4:7], msg[1:4]
        ok = self.guard.accept(topics.BASE_ACCEL, wd + lin, self.max_base_accel, "base acceleration")
        self._base_input(msg[0], "accel", (wd, lin) if ok else None)

    def _base_input(self, t_ns: int, key: str, value) -> None:
        if value is None:  # refused: hold the last good value
            value = self.base.omega if key == "twist" else (self.base.omega_dot, self.base.linear_accel)
        if self.mode == "realtime":
            if key == "twist":
                self.base = BaseSample(value, self.base.omega_dot, self.base.linear_accel)
            else:
                self.base = BaseSample(self.base.omega, value[0], value[1])
            return
        k = step_index(t_ns, self.dt_ns)
        self.base_join.add(k, key, value)
        if k in (self.k, self.k + 1):  # step k's own base motion, or the next step's (secant)
            self._lockstep_advance()

    def _on_voltage(self, msg: tuple) -> None:  # (t_ns, names, position, velocity, effort): wire
        t_ns, names, _position, _velocity, effort = msg
        if len(names) != len(effort):
            self.guard.refuse(topics.MOTOR_VOLTAGE, "name and effort lengths differ")
            return
        k = step_index(t_ns, self.dt_ns)
        for joint, volts in zip(names, effort, strict=True):
            if joint not in self.voltage:
                self.guard.refused[topics.MOTOR_VOLTAGE] += 1
                continue
            if self.guard.accept(topics.MOTOR_VOLTAGE, (volts,), self.max_input_voltage, f"{joint} voltage"):
                self.voltage[joint] = float(volts)
                if self.mode == "realtime" and joint in self.last_voltage_step:
                    self.last_voltage_step[joint] = self.k  # only a good value feeds the watchdog
            if self.mode == "lockstep":
                self.volt_join.add(k, f"v:{joint}", self.voltage[joint])
        if self.mode == "lockstep" and k == self.k:
            self._lockstep_advance()

    # -------------------------------------------------------------- outputs
    def _publish_outputs(self, base: BaseSample) -> None:
        """Step k's outputs: first what the controller waits for (the loop's critical path), then
        (lockstep) /clock t_k if it is still due, then what only recorders read."""
        t_ns = self.k * self.dt_ns
        out = self.plant.outputs(base)
        self.pub_joints.publish(
            wire.joint_states(
                t_ns,
                (out.eta, out.eps),
                (out.eta_d, out.eps_d),
                (out.torque_motor_az, out.torque_motor_el),
            )
        )
        self.pub_rate.publish(wire.los_rate(t_ns, out.omega_A))
        self._publish_clock_once()
        self.pub_angle.publish(wire.los_angle(t_ns, out.los_angle_e, out.los_angle_d))
        self.pub_dist.publish(
            wire.disturbance(
                t_ns,
                out.disturbance_dynamic_az,
                out.disturbance_dynamic_el,
                out.disturbance_static_az,
                out.disturbance_static_el,
            )
        )
        self.pub_current.publish(wire.motor_current(t_ns, (out.current_az, out.current_el)))
        self.published += 1

    def _diag_values(self) -> dict[str, object]:
        values: dict[str, object] = {"step": self.k, "sim_time_s": f"{self.k * self.dt:.6f}"}
        values["published_steps"] = self.published
        values.update(self.guard.summary())
        if self.mode == "realtime":
            values["watchdog"] = (
                f"engaged on {', '.join(self.starved)} (0 V applied)" if self.starved else "ok"
            )
            values["ticks"] = self.ticks
            values["overruns"] = self.overruns
            values["scheduling"] = self.priority_status
            values.update(self.jitter_summary())
        return values

    def jitter_summary(self) -> dict[str, str]:
        """Control-period jitter of the realtime timer, |tick interval - period|, over the last
        JITTER_WINDOW ticks, measured inside the node (no delivery latency in it)."""
        if len(self.tick_jitter_ns) < 2:
            return {}
        jit = sorted(self.tick_jitter_ns)
        pick = lambda q: jit[min(len(jit) - 1, int(q * len(jit)))] / 1000.0  # noqa: E731
        return {"period_jitter_p50_us": f"{pick(0.5):.1f}", "period_jitter_p99_us": f"{pick(0.99):.1f}"}

    def _publish_diag(self) -> None:
        level, text = "OK", "running"
        if self.mode == "realtime" and self.starved:
            level, text = (
                "WARN",
                f"watchdog: no valid voltage command for {', '.join(self.starved)}, applying 0 V",
            )
        elif self.guard.total:
            level, text = "WARN", f"{self.guard.total} input(s) refused"
        if self.done:
            text = "run complete"
        self.pub_diag.publish(
            messages.diagnostics(self.k * self.dt_ns, self.get_name(), level, text, self._diag_values())
        )

    # ------------------------------------------------------------- lockstep
    def _on_ready(self, msg) -> None:
        announced = parse_ready(msg.data)
        if announced is None:
            self.get_logger().warn(f"{topics.LOCKSTEP_READY}: ignored malformed announcement {msg.data!r}")
            return
        self.ready[announced[0]] = announced[1]

    def _graph_ready(self) -> list[str]:
        """What the graph still lacks before step 0 (docs/third_party_controller.md): nodes that
        have not announced, the plant's topics without enough matched subscribers, inputs without a
        publisher. By default ([auto]) the awaits derive from the announcements: every node that
        publishes a topic the plant or an announced node reads must have announced, and each of
        the plant's publishers must have matched every announced reader (and every subscription
        the graph shows: a reader that did not announce must not stand in for one that did). The
        runner gives explicit lists instead."""
        if self.await_matched == [AUTO]:
            need = ports.announced_readers(self.ready, self.publishers_by_topic)
            for topic, n in need.items():
                need[topic] = max(n, self.count_subscribers(topic))
            lacking = self.unmatched([f"{topic}={n}" for topic, n in need.items()])
        else:
            lacking = self.unmatched(self.await_matched)
        read = list(INPUTS)  # topics someone needs from step 0, the plant's own publications aside
        if self.await_ready == [AUTO]:
            for subscribed in self.ready.values():
                read += [t for t in subscribed if t not in self.publishers_by_topic and t not in read]
            silent: dict[str, list[str]] = {}  # publishers that have not announced -> what they publish
            for topic in read:
                for name in sorted({i.node_name for i in self.get_publishers_info_by_topic(topic)}):
                    if name != self.get_name() and name not in self.ready:
                        silent.setdefault(name, []).append(topic)
            lacking += [
                f"{name} not ready (publishes {', '.join(pub)}; has not announced on {topics.LOCKSTEP_READY})"
                for name, pub in silent.items()
            ]
        else:
            lacking += [
                f"{name} not ready (not running, or its publishers not matched)"
                for name in self.await_ready
                if name not in self.ready
            ]
        for topic in read:
            if self.count_publishers(topic) == 0:
                lacking.append(f"{topic} has no publisher ({_expected_publisher(topic)} missing)")
        return lacking

    def _lockstep_supervise(self) -> None:
        now = time.monotonic()
        if self.done:
            return
        if not self.started:
            lacking = self._graph_ready()
            if not lacking:
                self.started = True
                self.last_progress = now
                self.start_wall = now  # GIMBAL_DONE reports the stepping time, start-up excluded
                self._begin_step(0)
            elif self._waited(lacking) > self.startup_timeout:
                self._fail(f"graph incomplete after {self.startup_timeout:.1f} s: " + "; ".join(lacking))
            return
        if now - self.last_print > 0.5:
            self.last_print = now
            protocol.emit(protocol.Progress(self.k, self.n_steps))
        if now - self.last_progress > self.input_timeout:
            self._fail(self._describe_stall())

    def _describe_stall(self) -> str:
        missing = []
        if not self.outputs_sent:
            keys = self.base_join.missing(self.k)
            if "twist" in keys:
                missing.append(topics.BASE_TWIST)
            if "accel" in keys:
                missing.append(topics.BASE_ACCEL)
        else:
            missing += [f"{topics.MOTOR_VOLTAGE} ({k[2:]})" for k in self.volt_join.missing(self.k)]
            ahead = self.base_join.missing(self.k + 1)
            missing += [
                f"{t} (step {self.k + 1})"
                for key, t in (("twist", topics.BASE_TWIST), ("accel", topics.BASE_ACCEL))
                if key in ahead
            ]
        parts = []
        for item in missing:
            topic = item.split(" ")[0]
            pubs = sorted({i.node_name for i in self.get_publishers_info_by_topic(topic)})
            who = ", ".join(pubs) if pubs else f"no publisher: {_expected_publisher(topic)} is not running"
            parts.append(f"{item} from {who}")
        return (
            f"step {self.k} (t = {self.k * self.dt:.3f} s) stalled for {self.input_timeout:g} s waiting for "
            + "; ".join(parts)
        )

    def _fail(self, reason: str) -> None:
        self.get_logger().error(reason)
        protocol.emit(protocol.Failed(reason))
        self.pub_diag.publish(
            messages.diagnostics(self.k * self.dt_ns, self.get_name(), "ERROR", reason, self._diag_values())
        )
        self.request_stop(1)

    def _begin_step(self, k: int) -> None:
        self.k = k
        self.outputs_sent = False
        self.clock_sent = False
        self._lockstep_advance()

    def _publish_clock_once(self) -> None:
        if not self.clock_sent:
            self.pub_clock.publish(wire.clock(self.k * self.dt_ns))
            self.clock_sent = True

    def _lockstep_advance(self) -> None:
        """Do whatever step k's inputs now allow (outputs, then integration); loop into later steps."""
        while self.started and not self.done:
            if not self.outputs_sent:
                joined = self.base_join.take(self.k)
                if joined is None:  # the base-motion node publishes base(k) on /clock t_(k-L)
                    self._publish_clock_once()
                    return
                self.step_base = _base_sample(joined)
                self.base = self.step_base
                self._publish_outputs(self.step_base)
                self.outputs_sent = True
                self.last_progress = time.monotonic()
                if self.k % self.diag_every == 0:
                    self._publish_diag()
            # The base motion of step k+1 (published one step ahead) makes the base rate within
            # the step the secant to the next sample: continuous across steps (docs/model.md).
            upcoming = self.base_join.pending.get(self.k + 1)
            if upcoming is None or not self.base_join.required.issubset(upcoming):
                return
            volts = self.volt_join.take(self.k)
            if volts is None:
                return
            self.plant.step(
                volts.get("v:azimuth", 0.0),
                volts.get("v:elevation", 0.0),
                self.step_base,
                self.dt,
                base_next=_base_sample(upcoming),
            )
            self.last_progress = time.monotonic()
            if self.n_steps and self.k + 1 >= self.n_steps:
                self.done = True
                self._publish_diag()
                wall = time.monotonic() - self.start_wall
                protocol.emit(protocol.Done(self.n_steps, wall))
                self.run_done()
                return
            self.k += 1
            self.outputs_sent = False
            self.clock_sent = False

    # ------------------------------------------------------------- realtime
    def _realtime_tick(self) -> None:
        if self.done:
            return
        if self.n_steps and self.k >= self.n_steps:  # a bounded realtime run (the runner's --mode realtime)
            self.done = True
            self.rt_wall_s = time.monotonic() - self.rt_start
            self._publish_diag()
            protocol.emit(protocol.Done(self.n_steps, time.monotonic() - self.rt_start))
            return
        now_ns = time.perf_counter_ns()
        if now_ns - self.last_progress_ns >= 500_000_000:  # by wall time: a slow tick is still progress
            self.last_progress_ns = now_ns
            protocol.emit(protocol.Progress(self.k, self.n_steps))
        if self.last_tick_ns:
            interval = now_ns - self.last_tick_ns
            self.tick_jitter_ns.append(abs(interval - self.dt_ns))
            self.overruns += interval > 2 * self.dt_ns
        self.last_tick_ns = now_ns
        self.ticks += 1
        starved = tuple(j for j, k in self.last_voltage_step.items() if self.k - k > self.watchdog_periods)
        if starved != self.starved:
            self.starved = starved
            if starved:
                self.get_logger().warn(
                    f"watchdog: no valid voltage for {', '.join(starved)} in {self.watchdog_periods}"
                    " periods, applying 0 V"
                )
            else:
                self.get_logger().info("watchdog: voltage commands are back")
            self._publish_diag()
        v_az = 0.0 if "azimuth" in starved else self.voltage["azimuth"]
        v_el = 0.0 if "elevation" in starved else self.voltage["elevation"]
        self.plant.step(v_az, v_el, self.base, self.dt)
        self.k += 1
        self.clock_sent = False
        self._publish_outputs(self.base)

    def finish(self) -> None:
        if self.mode == "realtime" and self.ticks:
            j = self.jitter_summary()
            p50, p99 = (
                (float(j[k]) for k in ("period_jitter_p50_us", "period_jitter_p99_us")) if j else (None, None)
            )
            protocol.emit(protocol.Realtime(self.ticks, self.overruns, self.rt_wall_s, p50, p99))
        if self.mode == "realtime" and len(self.tick_jitter_ns) >= 2:
            j = self.jitter_summary()
            protocol.emit(protocol.Jitter(float(j["period_jitter_p50_us"]), float(j["period_jitter_p99_us"])))
        if self.mode == "lockstep" and not self.done and self.exit_code == 0 and self.n_steps:
            protocol.emit(protocol.Interrupted(self.k, self.n_steps))


def _expected_publisher(topic: str) -> str:
    """The executable that should publish ``topic`` (for errors naming the culprit)."""
    roles = ports.publishers_of(topic) if topic in ports.TOPICS else []
    return " or ".join(ports.NODES[role].executable for role in roles) or "its publisher"


def _base_sample(joined: dict) -> BaseSample:
    omega_dot, linear = joined["accel"]
    return BaseSample(tuple(joined["twist"]), tuple(omega_dot), tuple(linear))


def main(argv: list[str] | None = None) -> None:
    exit_process(run_nodes([PlantNode], argv))


if __name__ == "__main__":
    main()
