"""base_motion_node: replays a scenario's base motion and LOS command profiles.

Profiles come from the ``motion`` parameter (JSON: ``{"base": BaseMotion spec, "commands":
CommandProfile spec}``, SI units, as the runner writes it) or, for a node started by hand, from the
constant parameters ``base_rate``, ``linear_accel``, ``cmd_los_rate`` (and ``cmd_los_angle``).

Lockstep: its signals are functions of time only, so it runs ``lookahead_steps`` (L) ahead of the
plant: on /clock t_0 it publishes steps 0..L, and whenever fewer than L/2 steps are left ahead of
/clock t_k, steps up to k+L (docs/architecture.md; the plant needs at least step k+1 at step k).
Realtime: a timer at ``control_rate`` on the node's clock (ROS time: wall, or /clock with
use_sim_time).
"""

from __future__ import annotations

import json
import math

from gimbal_common.deadlines import CATCH_UP_MAX, Deadlines
from gimbal_common.ros import messages, qos, topics, wire
from gimbal_common.ros.errors import NodeConfigError
from gimbal_common.ros.lockstep.announce import announce_ready_when_matched
from gimbal_common.ros.lockstep.follower import StepFollower
from gimbal_common.ros.node import GimbalNode, Status
from gimbal_common.ros.parameters import declare
from gimbal_common.ros.process import exit_process, run_nodes
from gimbal_common.ros.runtime_parameters import declare_runtime, declare_timing
from gimbal_common.timebase import NS_PER_S, step_index, step_time

from gimbal_plant.base import BaseMotion, CommandProfile
from gimbal_plant.profiles import Constant


def profiles_from_parameters(node_name: str, motion: str, base_rate, linear_accel, cmd_rate, cmd_angle):
    """Build (BaseMotion, CommandProfile) from the JSON spec, or from the constant parameters."""
    if motion:
        try:
            spec = json.loads(motion)
            return BaseMotion.from_spec(spec["base"]), CommandProfile.from_spec(spec["commands"])
        except (ValueError, KeyError, TypeError) as exc:
            raise NodeConfigError(f"{node_name}: parameter motion is not a valid motion spec: {exc}") from exc
    for name, value in (("base_rate", base_rate), ("linear_accel", linear_accel)):
        if len(value) != 3 or not all(math.isfinite(v) for v in value):
            raise NodeConfigError(
                f"{node_name}: parameter {name} must be 3 finite numbers (i, j, k), got {value}"
            )
    for name, value in (("cmd_los_rate", cmd_rate), ("cmd_los_angle", cmd_angle)):
        if len(value) not in (0, 2) or not all(math.isfinite(v) for v in value):
            raise NodeConfigError(
                f"{node_name}: parameter {name} must be [] or 2 finite numbers "
                f"(elevation, azimuth), got {value}"
            )
    base = BaseMotion([Constant(v) for v in base_rate], [Constant(v) for v in linear_accel])
    rate = [Constant(v) for v in cmd_rate] if cmd_rate else [None, None]
    angle = [Constant(v) for v in cmd_angle] if cmd_angle else [None, None]
    return base, CommandProfile(rate[0], rate[1], angle[0], angle[1])


class BaseMotionNode(GimbalNode):
    def __init__(self, name: str = "base_motion", **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.mode, self.dt_ns, self.dt, self.n_steps = declare_timing(self)
        self.follow_plant_clock(self.mode)  # realtime: the plant's /clock, unless use_sim_time is given
        motion = declare(self, "motion", "", "JSON motion spec {base, commands} in SI units (runner)")
        base_rate = declare(self, "base_rate", [0.0, 0.0, 0.0], "constant base rate about i, j, k, rad/s")
        linear = declare(
            self, "linear_accel", [0.0, 0.0, 0.0], "constant base acceleration along i, j, k, m/s^2"
        )
        cmd_rate = declare(
            self, "cmd_los_rate", [0.0, 0.0], "constant LOS rate command [elevation, azimuth], rad/s"
        )
        cmd_angle = declare(
            self, "cmd_los_angle", [0.0], "constant LOS angle command [elevation, azimuth], rad"
        )
        if cmd_angle == [0.0]:  # declared as a double array; one element means "not given"
            cmd_angle = []
        declare_runtime(self, "executor")
        realtime_priority = declare_runtime(self, "realtime_priority")
        self.lookahead = declare_runtime(self, "lookahead_steps")
        self.await_matched = declare_runtime(self, "await_matched")
        self.base, self.commands = profiles_from_parameters(
            name, motion, base_rate, linear, cmd_rate, cmd_angle
        )
        c = self.commands
        self.has_rates = c.rate_el is not None or c.rate_az is not None
        self.has_angles = c.has_angles

        self.pub_twist = self.counted_publisher(messages.TwistStamped, topics.BASE_TWIST, qos.LOOP)
        self.pub_accel = self.counted_publisher(messages.AccelStamped, topics.BASE_ACCEL, qos.LOOP)
        self.pub_rate = (
            self.counted_publisher(messages.Vector3Stamped, topics.CMD_LOS_RATE, qos.LOOP)
            if self.has_rates
            else None
        )
        self.pub_angle = (
            self.counted_publisher(messages.Vector3Stamped, topics.CMD_LOS_ANGLE, qos.LOOP)
            if self.has_angles
            else None
        )
        self.steps = StepFollower(self, self.n_steps, lambda _k: [topics.CLOCK], extra_steps=1)
        self.setup_diagnostics(self.mode, self.dt_ns, self._status)
        announce_ready_when_matched(self, self.await_matched)  # the plant's start gate
        if self.mode == "lockstep":
            self.wire_subscription(messages.Clock, topics.CLOCK, self._on_clock, qos.CLOCK)
        else:
            self.t_start_ns: int | None = None
            self.create_timer(self.dt, self._on_timer)
            # The first samples with the plant's first /clock: the timer's first tick comes a few
            # periods later, and the controller answers no plant sample before its command.
            self.wire_subscription(messages.Clock, topics.CLOCK, self._on_first_clock, qos.CLOCK)
            self.enter_realtime(realtime_priority)

    def _status(self) -> Status:
        return self.refusal_status({"next_step": self.steps.k})

    def publish_step(self, k: int, t_ns: int, t: float) -> None:
        sample = self.base.sample(t)
        self.pub_twist.publish_wired(wire.base_twist_wired(t_ns, sample.omega))
        self.pub_accel.publish_wired(wire.base_accel_wired(t_ns, sample.omega_dot, sample.linear_accel))
        rate_el, rate_az, angle_el, angle_az = self.commands.sample(t)
        if self.pub_rate is not None:
            self.pub_rate.publish_wired(wire.los_command_wired(t_ns, _or_zero(rate_el), _or_zero(rate_az)))
        if self.pub_angle is not None:
            self.pub_angle.publish_wired(wire.los_command_wired(t_ns, _or_zero(angle_el), _or_zero(angle_az)))

    def _on_clock(self, msg: tuple) -> None:  # (t_ns,): wire
        k = step_index(msg[0], self.dt_ns)
        # Publish every step up to k + lookahead not yet published; a run of N steps needs base
        # motion up to step N (the plant's last step integrates towards it). The plant needs step
        # k + 1 to integrate step k; further ahead takes this node off the loop's critical path
        # (the motion is a function of time alone), which bench/ measured. Refilled once half the
        # lookahead is used: bursts of L/2 steps wake the plant less often (4 of 4 pairs, ~2 %).
        steps = self.steps
        if steps.k > k + max(1, self.lookahead // 2):
            return
        while steps.k <= k + self.lookahead and (self.n_steps == 0 or steps.k <= self.n_steps):
            j = steps.k
            steps.begin(j)
            self.publish_step(j, j * self.dt_ns, step_time(j, self.dt))
            steps.end(j)

    def _on_first_clock(self, _msg: tuple) -> None:
        if self.t_start_ns is None:
            self._on_timer()

    def _on_timer(self) -> None:
        """Every step whose deadline (j periods on the node's clock: the plant's steps, from step 0,
        ``Deadlines.following``) has passed: rcl's timer fires once for a /clock that jumped
        several periods, this publishes each of them at its own time."""
        now_ns = self.get_clock().now().nanoseconds
        if self.t_start_ns is None:
            self.deadlines = Deadlines.following(now_ns, self.dt_ns)
            self.t_start_ns = self.deadlines.start_ns
            self.run_started = True  # the plant's /clock runs: no more announcements
        due = self.deadlines.due(now_ns)
        for _ in range(CATCH_UP_MAX):
            if self.steps.k > due:
                break
            j = self.steps.k
            self.publish_step(
                j, self.deadlines.deadline(j), (self.deadlines.deadline(j) - self.t_start_ns) / NS_PER_S
            )
            self.steps.k += 1  # realtime: a count of the samples, on the node's clock
        self.diagnostics_after_step()


def _or_zero(v: float) -> float:
    return 0.0 if math.isnan(v) else v


def main(argv: list[str] | None = None) -> None:
    exit_process(run_nodes([BaseMotionNode], argv))


if __name__ == "__main__":
    main()
