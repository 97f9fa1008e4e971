"""gyro_node: the rate gyro on the inner gimbal (gimbal_sensors.gyro, eq 18).

Subscribes to the plant's true LOS rate (/gimbal/los_rate) and publishes the measurement on
/gimbal/gyro (sensor_msgs/Imu, angular_velocity in frame gimbal_inner).

Lockstep: the exact ZOH discretization is strictly proper, so on los_rate(k) the node advances its
filter and publishes gyro(k+1) at once (and gyro(0) before that on the first step): the gyro's hop
overlaps the controller's instead of adding to the critical path (docs/architecture.md).
Realtime: a timer at ``sample_rate`` advances the filter with the latest true rate, one sample for
every period of its clock (a /clock that jumped several periods: each of them). When no accepted
true rate has arrived for ``rate_timeout_periods`` periods of this node's clock (the plant's /clock:
simulation time, ``hygiene.StalenessWatch``), the gyro publishes nothing instead of measuring a
frozen rate (a dead or stalled plant must not look like a still gimbal): the controller's gyro
timeout then stops the loop and the plant's watchdog applies 0 V. /diagnostics says so (WARN "true
rate stale", count ``stale_rate_samples``); it resumes with the next accepted rate. Faults
(gimbal_common.faults, the row of each sample's step): stuck, bias and noise change the published
value through the kernel the engine's loop calls; a ``gyro_dropout`` publishes nothing
(``dropped_samples`` on /diagnostics). While a fault is active /diagnostics names it.
"""

from __future__ import annotations

from gimbal_common.compiled import note
from gimbal_common.deadlines import CATCH_UP_MAX, Deadlines
from gimbal_common.ros import messages, qos, topics, wire
from gimbal_common.ros.hygiene import StalenessWatch
from gimbal_common.ros.lockstep.announce import announce_ready_when_matched
from gimbal_common.ros.lockstep.follower import StepFollower
from gimbal_common.ros.node import GimbalNode, Status
from gimbal_common.ros.parameters import CoreParameters
from gimbal_common.ros.process import exit_process, run_nodes
from gimbal_common.ros.runtime_parameters import declare_faults, declare_runtime, declare_timing
from gimbal_common.timebase import step_index

from gimbal_common import faults
from gimbal_sensors import compiled
from gimbal_sensors.gyro import RateGyro
from gimbal_sensors.kernels import faulty_gyro_output
from gimbal_sensors.params import GyroParams


class GyroNode(GimbalNode):
    def __init__(self, name: str = "gyro", **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.mode, self.dt_ns, self.dt, self.n_steps = declare_timing(self, "sample_rate")
        self.follow_plant_clock(self.mode)  # realtime: the plant's /clock, unless use_sim_time is given
        self.seed = declare_runtime(self, "seed")
        self.max_rate = declare_runtime(self, "max_input_rate")
        self.rate_timeout_periods = declare_runtime(self, "rate_timeout_periods")
        self.rate_watch = StalenessWatch(
            self, "true LOS rate", self.rate_timeout_periods, self.dt_ns, "not publishing"
        )
        self.dropped_samples = 0  # samples not sent for a gyro_dropout fault
        declare_runtime(self, "executor")
        realtime_priority = declare_runtime(self, "realtime_priority")
        self.faults = declare_faults(self, "gyro")
        self.last_published = (0.0, 0.0, 0.0)
        self.await_matched = declare_runtime(self, "await_matched")
        self.cfg = CoreParameters.of(self, GyroParams, fixed="gyro")
        self.gyro = RateGyro(self.cfg.value, self.dt, seed=self.seed)
        note(compiled.BUILD, self.get_logger().info, "the gyro's and the pick-off's kernels")
        self.true_rate = (0.0, 0.0, 0.0)
        self.started = False
        self.steps = StepFollower(self, self.n_steps, lambda _k: [topics.LOS_RATE])  # lockstep
        self.pub = self.counted_publisher(messages.Imu, topics.GYRO, qos.LOOP)
        reader = qos.loop_reader(self.mode)  # realtime: the latest samples, not a backlog
        self.wire_subscription(messages.Vector3Stamped, topics.LOS_RATE, self._on_rate, reader)
        self.setup_diagnostics(self.mode, self.dt_ns, self._status)
        announce_ready_when_matched(self, self.await_matched)  # the plant's start gate
        if self.mode == "realtime":
            self.create_timer(self.dt, self._on_timer)
            self.enter_realtime(realtime_priority)

    def _publish(self, t_ns: int, y, first: bool = False) -> None:
        """Publish sample t_ns = k dt of model output y, under the step's faults (stuck: the last
        published value; bias, noise: added), as the engine's loop does."""
        if self.faults:
            row = self.fault_row_at(step_index(t_ns, self.dt_ns))
            if row[faults.F_GYRO_DROP] != 0.0:  # nothing is sent; the last sent value stays the last
                self.dropped_samples += 1
                return
            last = tuple(y) if first else self.last_published
            y = faulty_gyro_output(row, y[0], y[1], y[2], last[0], last[1], last[2])
        self.last_published = tuple(y)
        self.pub.publish_wired(wire.gyro_wired(t_ns, y))

    def _on_rate(self, msg: tuple) -> None:  # (t_ns, x, y, z): wire
        w = msg[1:4]
        if self.guard.accept(topics.LOS_RATE, w, self.max_rate, "true LOS rate"):
            self.true_rate = w
            if self.mode == "realtime":  # only an accepted rate is a fresh one
                self.rate_watch.arrived(self.get_clock().now().nanoseconds)
                if not self.started:  # the first sample with the plant's first: its timer ticks later
                    self._on_timer()
        if self.mode != "lockstep":
            return
        k = step_index(msg[0], self.dt_ns)
        if not self.started:
            self.started = True
            self._publish(k * self.dt_ns, self.gyro.initial_output(self.true_rate), first=True)
        self.steps.begin(k)
        y = self.gyro.step(self.true_rate)
        if self.n_steps == 0 or k + 1 < self.n_steps:
            self._publish((k + 1) * self.dt_ns, y)
        self.steps.end(k)

    def finish(self) -> None:
        self.rate_watch.close()
        if self.mode == "lockstep":
            self.steps.finish()

    def _status(self) -> Status:
        values: dict[str, object] = {"seed": self.seed}
        if self.mode == "realtime":
            values["stale_rate_samples"] = self.rate_watch.stale_samples
        if self.faults:
            values["dropped_samples"] = self.dropped_samples
        level, text, values = self.refusal_status(values)
        if self.rate_watch.stale_now:
            level, text = "WARN", "true rate stale: not publishing"
        return self.fault_status(level, text, values)

    def _on_timer(self) -> None:
        """Every sample whose deadline (j periods on the node's clock: the plant's steps, from step
        0, ``Deadlines.following``) has passed: rcl's timer fires once for a /clock that jumped
        several periods, this publishes each of them, the latest true rate held over them."""
        now_ns = self.get_clock().now().nanoseconds
        if not self.rate_watch.fresh(now_ns):
            return
        if not self.started:
            self.started = True
            self.deadlines = Deadlines.following(now_ns, self.dt_ns)
            self.sample_j = 0
            self._publish(self.deadlines.start_ns, self.gyro.initial_output(self.true_rate), first=True)
            return
        due = self.deadlines.due(now_ns)
        for _ in range(CATCH_UP_MAX):
            if self.sample_j >= due:
                break
            self.sample_j += 1
            self._publish(self.deadlines.deadline(self.sample_j), self.gyro.step(self.true_rate))
        self.diagnostics_after_step()


def main(argv: list[str] | None = None) -> None:
    exit_process(run_nodes([GyroNode], argv))


if __name__ == "__main__":
    main()
