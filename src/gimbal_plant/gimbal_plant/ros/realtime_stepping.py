"""plant_node's realtime time, as on hardware: a steady wall-clock timer at ``control_rate``; each
tick integrates one period with the latest voltage and base motion and publishes the new outputs
and /clock. Ticks are on absolute deadlines of the steady clock (start + k dt,
``gimbal_common.deadlines``): a callback does every tick whose deadline has passed, so simulated
time never drifts from the steady clock and a run of n steps takes n periods; a tick later than a
period is an overrun. The timer wakes each tick ``wake_margin_us`` early and the tick waits the
rest to its deadline (``deadlines.wait_until``): the timer's wake-up and the executor's dispatch
are late by more than that wait. The watchdog applies 0 V to a joint when no accepted voltage for
it arrived for ``watchdog_periods`` periods. Ticks, overruns, tick lateness and sample-to-command
latency are counted and reported (on /diagnostics and, once the bounded run is done or at exit,
``protocol.Realtime``)."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from gimbal_common.deadlines import Deadlines, Durations, wait_until
from gimbal_common.ros.clocks import steady_clock
from gimbal_common.ros.hygiene import LapseLog
from gimbal_common.ros.scheduling import policy_now

from gimbal_common import protocol
from gimbal_plant.base import BaseSample
from gimbal_plant.command_timing import CommandTiming
from gimbal_plant.watchdog import Watchdog

if TYPE_CHECKING:
    from gimbal_plant.plant_node import PlantNode

PROGRESS_PERIOD_NS = 500_000_000  # realtime progress by wall time: a slow tick is still progress
CATCH_UP_MAX = 20  # ticks one timer callback catches up on before the executor's turn
FIRST_TICK_AFTER_NS = 5_000_000  # from the real-time start to tick 1's wake-up, at least
SENT_RING = 4096  # steps whose output time is kept for the sample-to-command latency


class RealtimeStepping:
    """Time advances on a steady wall-clock timer; the latest inputs are held."""

    def __init__(self, node: PlantNode) -> None:
        self.node = node
        # Per joint: the last step with an accepted voltage (a refused one is no command).
        self.watchdog = Watchdog(node.voltage_joints, node.watchdog_periods)
        self.lapses = LapseLog(node, "watchdog: no valid voltage", "applying 0 V")
        self.ticks = 0
        self.overruns = 0  # ticks that woke more than one period after their deadline
        self.commands = CommandTiming()
        self.lateness = Durations()  # each tick's wake-up minus its deadline
        self.latency = Durations()  # step k's outputs out to its first voltage command back
        self.sent_at: list[tuple[int, int] | None] = [None] * SENT_RING
        self.clock = time.monotonic_ns  # the steady clock the ticks are on
        self.deadlines = Deadlines(self.clock(), node.dt_ns)
        self.last_progress_ns = 0
        self.wall_s: float | None = None  # wall time of a bounded run's n_steps ticks
        self.reported = False
        self.priority_status = "normal (realtime_priority 0)"

    def begin(self) -> None:
        node = self.node
        if node.gate is not None:  # the runner's realtime runs: start once the graph is up (bounded)
            node.gate.open_when_complete(self._start, lambda: node.k * node.dt_ns)
        else:
            self._start()

    def _start(self) -> None:
        node = self.node
        # Every thread of the process now; threads started later (the executor's) inherit it.
        self.priority_status = node.enter_realtime(node.realtime_priority)
        timer = node.create_timer(node.dt, self._tick, clock=steady_clock())
        # The deadlines on the timer's own grid (its period, its next wake-up; the clock read
        # first, so no deadline is further than the margin from its wake-up): a wake-up finding
        # the next deadline further than that has nothing to do (Deadlines.start_of).
        period_ns = timer.timer_period_ns
        now_ns = self.clock()
        first_wake = now_ns + timer.time_until_next_call()
        # Tick 1 once step 0's outputs have been through the graph (their first calls cost several
        # periods): the timer's wake-ups before it find nothing due.
        first_wake += period_ns * max(0, -(-(now_ns + FIRST_TICK_AFTER_NS - first_wake) // period_ns))
        self.deadlines = Deadlines.early(first_wake, period_ns, node.wake_margin_ns)
        self._publish(node.base)

    def _publish(self, base: BaseSample) -> None:
        node = self.node
        self.sent_at[node.k % SENT_RING] = (node.k, time.monotonic_ns())
        node.publish_outputs(base)

    def on_base(self, _t_ns: int, key: str, value) -> None:
        node = self.node
        if key == "twist":
            node.base = BaseSample(value, node.base.omega_dot, node.base.linear_accel)
        else:
            node.base = BaseSample(node.base.omega, value[0], value[1])

    def on_voltage(self, k: int, _received: list[str], accepted: list[str]) -> None:
        self.watchdog.feed(accepted, self.node.k)  # only a good value feeds the watchdog
        if accepted:
            self.commands.observe(self.node.k, k)
            sent = self.sent_at[k % SENT_RING]
            if sent is not None and sent[0] == k:  # the first command of step k
                self.latency.add(time.monotonic_ns() - sent[1])
                self.sent_at[k % SENT_RING] = None

    def _tick(self) -> None:
        """Every tick whose deadline has passed, then the next one if its deadline is within the
        margin, at its deadline (``Deadlines.start_of``): rcl's timer skips the periods it missed
        (a bounded run then took longer than its duration), this catches up on them, CATCH_UP_MAX
        at most before the executor's other work gets its turn."""
        node = self.node
        if node.done:
            return
        now_ns = self.clock()
        stepped = False
        for _ in range(CATCH_UP_MAX):
            if node.n_steps and node.k >= node.n_steps:
                break
            start_ns = self.deadlines.start_of(node.k + 1, now_ns, node.wake_margin_ns)
            if start_ns is None:
                break
            self._step(wait_until(start_ns, now_ns, self.clock))
            now_ns = self.clock()
            stepped = True
        if stepped:  # a /diagnostics due (its timer, the watchdog) in the slack after the ticks
            node.diagnostics_after_step()
        if node.n_steps and node.k >= node.n_steps:  # a bounded realtime run (the runner's --mode realtime)
            self.wall_s = (now_ns - self.deadlines.start_ns) / 1e9
            node.finish_run()
            self._report()  # before Done: the runner puts it into the recording
            protocol.emit(protocol.Done(node.n_steps, self.wall_s))
            node.get_logger().info(
                f"duration done: {node.n_steps} steps ({node.n_steps * node.dt:g} s) in {self.wall_s:.2f} s"
            )
            node.run_done()  # by hand: exit 0 (the others, on its /clock, go idle)
        if now_ns - self.last_progress_ns >= PROGRESS_PERIOD_NS:
            self.last_progress_ns = now_ns
            protocol.emit(protocol.Progress(node.k, node.n_steps))

    def _step(self, now_ns: int) -> None:
        """Tick k + 1: integrate step k with the latest inputs, publish step k + 1's outputs."""
        node = self.node
        late = now_ns - self.deadlines.deadline(node.k + 1)
        self.lateness.add(late)
        self.overruns += late > node.dt_ns
        self.ticks += 1
        self._watch_voltages()
        v_az, v_el = self.watchdog.voltages(node.voltage["azimuth"], node.voltage["elevation"])
        node.plant.step(v_az, v_el, node.base, node.dt, fault=node.fault_row(), torque=node.torque())
        node.kill_due()  # realtime: time goes on while the runner kills
        node.next_step()
        self._publish(node.base)

    def _watch_voltages(self) -> None:
        """The watchdog: which joints had no accepted voltage for ``watchdog_periods`` periods.
        Every change is on /diagnostics (after the tick), with the count (watchdog_trips); a trip
        is a lapse of ``LapseLog`` (a long one logged as it happens, brief ones as a digest). The
        wait for a joint's first command (a realtime plant started before its controller) is no
        trip."""
        node, watchdog = self.node, self.watchdog
        if watchdog.check(node.k):
            starved = watchdog.starved
            if starved and watchdog.first_wait():
                node.get_logger().info(
                    f"watchdog: no voltage command yet for {', '.join(starved)};"
                    " applying 0 V until one arrives"
                )
            elif starved:
                if not self.lapses.active:
                    self.lapses.begin()
            elif watchdog.trips:
                self.lapses.end()
            else:
                node.get_logger().info("watchdog: voltage commands arrived")
            node.diagnostics_event(node.k * node.dt_ns)
        if self.lapses.active:
            fed = min(watchdog.last_fed[j] for j in watchdog.starved)
            self.lapses.lasting((node.k - fed) * node.dt_ns, ", ".join(watchdog.starved))

    def timing_summary(self) -> dict[str, str]:
        """Tick lateness and sample-to-command latency, µs (``gimbal_common.deadlines``)."""
        out = {f"lateness_{q}_us": f"{v:.1f}" for q, v in self.lateness.summary_us().items()}
        out.update({f"latency_{q}_us": f"{v:.1f}" for q, v in self.latency.summary_us().items()})
        return out

    def diagnostic_values(self) -> dict[str, object]:
        return {
            **self.watchdog.diagnostic_values(),
            "ticks": self.ticks,
            "overruns": self.overruns,
            "scheduling": policy_now(self.priority_status),
            **self.timing_summary(),
            **self.commands.summary(),
        }

    def status(self, level: str, text: str) -> tuple[str, str]:
        return self.watchdog.status(level, text)

    def finish(self) -> None:
        self.lapses.close()
        if not self.ticks:
            return
        timing = self.commands.summary()
        if timing:
            over = ", ".join(f">{n}: {self.commands.gaps_over(n)}" for n in (20, 50, 100, 200))
            t = timing
            self.node.get_logger().info(
                f"voltage commands: age p50 {t['command_age_p50_periods']}, p99"
                f" {t['command_age_p99_periods']}"
                f" periods; gap p99 {t['command_gap_p99_periods']}, p99.9 {t['command_gap_p999_periods']},"
                f" max {t['command_gap_max_periods']} periods (ending at step"
                f" {t['command_gap_max_end_step']});"
                f" gaps {over}; watchdog ({self.node.watchdog_periods} periods) tripped {self.watchdog.trips}"
                f" times in {self.ticks} ticks"
            )
        if not self.reported:
            self._report()

    def _report(self) -> None:
        """The run's timing to the runner (``protocol.Realtime``), once: as the bounded run ends,
        else at exit; the lateness also as ``protocol.Jitter``."""
        self.reported = True
        late, lat = self.lateness.summary_us(), self.latency.summary_us()
        fields = {f"lateness_{q}_us": v for q, v in late.items()}
        fields.update({f"latency_{q}_us": v for q, v in lat.items()})
        protocol.emit(
            protocol.Realtime(
                self.ticks, self.overruns, self.wall_s, **fields, scheduling=policy_now(self.priority_status)
            )
        )
        if late:
            protocol.emit(protocol.Jitter(late["p50"], late["p99"]))
