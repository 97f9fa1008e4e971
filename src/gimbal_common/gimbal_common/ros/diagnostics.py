"""/diagnostics, every node's one mechanism (a mixin of GimbalNode). In lockstep every DIAG_PERIOD_S
of simulation time, stamped t_k, so recordings repeat. In realtime once a second on a steady timer,
which only makes the report due: it goes out in the slack after the node's next step
(``diagnostics_after_step``), never while a plant tick is due (the composed graph's nodes share
one thread, and a report running at a tick's wake-up delayed the tick by its length); a report due
a whole period with no step since (no plant: nothing steps) goes out from the timer. What changes
inside a step (a fault's window, the plant's watchdog) is reported the same way
(``diagnostics_event``). The status a node reports: its own values, WARN for refused inputs
(``refusal_status``)."""

from __future__ import annotations

from collections.abc import Callable

from gimbal_common.ros import messages, qos, topics
from gimbal_common.ros.clocks import steady_clock
from gimbal_common.ros.ports import DIAG_PERIOD_S, diag_every

Status = tuple[str, str, dict[str, object]]  # /diagnostics level, message, values


class NodeDiagnostics:
    """GimbalNode's /diagnostics (it provides ``counted_publisher``, ``guard`` and the node API)."""

    def setup_diagnostics(
        self,
        mode: str,
        dt_ns: int,
        status: Callable[[], Status],
        *,
        stamp_ns: Callable[[], int] | None = None,
        clock=None,
    ) -> None:
        """/diagnostics, every node's one mechanism: in realtime due once a second on a timer (of
        ``clock``, the steady clock by default; stamped ``stamp_ns()``, the node's time by
        default) and sent after the node's next step (``diagnostics_after_step``); in lockstep
        every DIAG_PERIOD_S of simulation time via ``diagnostics_tick(k)`` (stamped t_k, so
        recordings repeat). ``status()`` returns (level, message, values)."""
        self._diag_status = status
        self._diag_every = diag_every(dt_ns)
        self._diag_dt_ns = dt_ns
        self._diag_pub = self.counted_publisher(messages.DiagnosticArray, topics.DIAGNOSTICS, qos.DIAGNOSTICS)
        self._diag_realtime = mode == "realtime"
        self._diag_due = False  # realtime: a report waits for the end of the node's next step
        self._diag_now = stamp_ns or (lambda: self.get_clock().now().nanoseconds)
        if self._diag_realtime:
            # On the steady clock by default: a node on the plant's /clock still reports its health
            # while there is no plant (stamped with its clock's time, 0 until /clock comes).
            self.create_timer(DIAG_PERIOD_S, self._diagnostics_timer, clock=clock or steady_clock())

    def _diagnostics_timer(self) -> None:
        """Realtime: the report is due, for the end of the node's next step; one still due from the
        last period (no step came: no plant) goes out now."""
        if self._diag_due:
            self.publish_diagnostics(self._diag_now())
        self._diag_due = True

    def diagnostics_after_step(self) -> None:
        """Realtime, at the end of a step's work (its outputs out): the report, if one is due. Its
        cost then falls in the slack before the plant's next tick, not on its wake-up."""
        if self._diag_due:
            self.publish_diagnostics(self._diag_now())

    def diagnostics_event(self, t_ns: int) -> None:
        """Something the status shows changed at step time ``t_ns``: in lockstep the report goes
        out now, stamped ``t_ns``; in realtime it is due, for the end of this step."""
        if self._diag_realtime:
            self._diag_due = True
        else:
            self.publish_diagnostics(t_ns)

    def diagnostics_tick(self, k: int) -> None:
        """Lockstep: publish /diagnostics if step k is a diagnostics step."""
        if k % self._diag_every == 0:
            self.publish_diagnostics(k * self._diag_dt_ns)

    def publish_diagnostics(self, t_ns: int, override: tuple[str, str] | None = None) -> None:
        """Publish the node's status now, stamped ``t_ns``; ``override`` = (level, message) replaces
        the status's own (e.g. the ERROR of a failed run)."""
        self._diag_due = False
        level, text, values = self._diag_status()
        if override is not None:
            level, text = override
        self._diag_pub.publish(messages.diagnostics(t_ns, self.get_name(), level, text, values))

    def refusal_status(self, values: dict[str, object]) -> Status:
        """The status every node reports unless something more urgent holds: WARN with the count if
        any input was refused (``guard``), else OK; ``values`` plus the refused count per topic."""
        refused = self.guard.total
        values = {**values, **self.guard.summary()}
        if refused:
            return "WARN", f"{refused} input(s) refused", values
        return "OK", "running", values
