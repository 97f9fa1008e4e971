"""The lockstep supervisor of the node that owns time (the plant): once the start gate is open, it
reports progress to the runner (``protocol.Progress``) and fails the run, naming the silent input
and its publisher, when no step progressed for ``input_timeout`` s; the node reports completion
with ``done()``. A failure (``fail_run``) is one ``protocol.Failed`` report, an ERROR on
/diagnostics and exit code 1: never a hang."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from gimbal_common import protocol
from gimbal_common.ros.clocks import steady_clock
from gimbal_common.ros.lockstep.stall import describe, undelivered
from gimbal_common.timebase import NS_PER_S

if TYPE_CHECKING:
    from gimbal_common.ros.lockstep.gate import StartGate
    from gimbal_common.ros.node import GimbalNode

PROGRESS_PERIOD_S = 0.5  # protocol.Progress about twice a second
POLL_PERIOD_S = 0.05  # the supervisor's steady-clock timer (the start gate looks more often: GATE_POLL_S)


def fail_run(node: GimbalNode, reason: str, t_ns: int) -> None:
    """The run cannot go on: log it, report ``protocol.Failed``, an ERROR on /diagnostics stamped
    ``t_ns`` (the node's own values), and stop the node with exit code 1."""
    node.get_logger().error(reason)
    protocol.emit(protocol.Failed(reason))
    node.publish_diagnostics(t_ns, ("ERROR", reason))
    node.request_stop(1)


class LockstepSupervisor:
    """Opens ``gate`` and calls ``start()`` (step 0); then watches the steps: ``step()`` is the
    node's current step, ``waiting_for()`` lists (topic, what) the current step still waits for,
    the node calls ``progressed()`` whenever a step moved on and ``done()`` after the last."""

    def __init__(
        self,
        node: GimbalNode,
        gate: StartGate,
        *,
        n_steps: int,
        dt_ns: int,
        input_timeout: float,
        step: Callable[[], int],
        start: Callable[[], None],
        waiting_for: Callable[[], list[tuple[str, str]]],
    ) -> None:
        self.node = node
        self.gate = gate
        self.n_steps = n_steps
        self.dt_ns = dt_ns
        self.input_timeout = input_timeout
        self.step = step
        self._start = start
        self.waiting_for = waiting_for
        self.started = False
        self.finished = False
        self.held = False  # at a node_kill's step: no more steps, no stall (the runner ends the run)
        self.start_wall = time.monotonic()
        self.last_progress = self.start_wall
        self.last_report = 0.0
        self._timer = None

    def begin(self) -> None:
        """Wait at the start gate (bounded); then step 0 and the watch."""
        self.gate.open_when_complete(self._open, lambda: self.step() * self.dt_ns)

    def _open(self) -> None:
        self.started = True
        self.last_progress = self.start_wall = time.monotonic()  # Done reports the stepping time
        self._timer = self.node.create_timer(POLL_PERIOD_S, self._watch, clock=steady_clock())
        self._start()

    def progressed(self) -> None:
        self.last_progress = time.monotonic()

    def hold(self) -> None:
        """Take no more steps and report no stall: the runner, told of a node_kill at this step,
        kills the node and stops the graph."""
        self.held = True

    def done(self) -> None:
        """The last step is integrated: report the stepping time (start-up excluded)."""
        self.finished = True
        protocol.emit(protocol.Done(self.n_steps, time.monotonic() - self.start_wall))

    def _watch(self) -> None:
        if self.finished or self.node.stop_requested:
            self._timer.cancel()
            return
        now = time.monotonic()
        if now - self.last_report > PROGRESS_PERIOD_S:
            self.last_report = now
            protocol.emit(protocol.Progress(self.step(), self.n_steps))
        if now - self.last_progress > self.input_timeout and not self.held:
            self._timer.cancel()
            fail_run(self.node, self._describe_stall(), self.step() * self.dt_ns)

    def _describe_stall(self) -> str:
        k = self.step()
        waiting = self.waiting_for()
        parts = [f"{what} from {self.gate.publishers_of(topic)}" for topic, what in waiting]
        # Whether what it waits for reached this node's readers and was never handed over (the run
        # fails: taking it now changes nothing; in-process inputs come another way).
        readers = [t for t, _what in waiting if t not in self.node.local_inputs]
        held = describe(undelivered(self.node, readers), self.dt_ns)
        return (
            f"step {k} (t = {k * self.dt_ns / NS_PER_S:.3f} s) stalled for {self.input_timeout:g} s"
            " waiting for " + "; ".join(parts) + f" (undelivered in its readers: {held})"
        )
