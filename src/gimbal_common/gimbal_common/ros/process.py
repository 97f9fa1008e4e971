"""A node process's life cycle: init, executor, SIGINT/SIGTERM, exit code.

rclpy's own signal handlers are replaced by ours: SIGINT and SIGTERM set a flag, the spin loop sees
it within one poll period (``spin_while``), the node finalizes (``GimbalNode.finish``), and the process
exits 0. A node the runner started is tied to it (``gimbal_common.ros.lifeline``): it gets SIGTERM
when the runner dies and stops itself once re-parented. A node that fails (e.g. a lockstep input
timed out) sets ``exit_code`` and stops.

Executor: ``rclpy.experimental.EventsExecutor`` (fewer µs per round trip than SingleThreadedExecutor:
bench/ measures both), spinning in its own C++ loop between two checks of the stop conditions
(``spin_while``).
"""

from __future__ import annotations

import contextlib
import faulthandler
import signal
import sys
import time
from collections.abc import Callable, Sequence

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from gimbal_common import protocol
from gimbal_common.process_exit import leave_now
from gimbal_common.ros import scheduling
from gimbal_common.ros.clocks import steady_clock
from gimbal_common.ros.errors import NodeConfigError
from gimbal_common.ros.lifeline import CHECK_PERIOD_S, Lifeline, tie_to_parent
from gimbal_common.ros.node import GimbalNode
from gimbal_common.ros.paramcheck import params_file_problems, undeclared

EXECUTORS = ("events", "single_threaded")


def make_executor(kind: str = "events") -> Executor:
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    if kind == "single_threaded":
        return SingleThreadedExecutor()
    raise ValueError(f"executor must be one of {EXECUTORS}, got {kind!r}")


# A node process still alive this long after its stop signal writes every thread's stack to its
# stderr (faulthandler), so that a stop that hangs names where: before its runner's shortest grace
# ends it (gimbal_ws.common.process.INTERRUPT_GRACE_S, 5 s; a test keeps it so). Normal stops take
# under 2.2 s, loaded.
STACKS_AFTER_STOP_S = 4.0


class StopFlag:
    """SIGINT/SIGTERM set ``signalled`` (the first signal's number) and count; a second signal asks
    for a shorter stop (e.g. the composed recorder's drain gives up). ``lifeline``: the tie to the
    runner that started this process (a re-parented process stops itself). ``stacks_after_s``:
    once signalled, the process's threads' stacks are written to stderr if it still runs this many
    seconds later (None: never; a process that drains a recording takes longer by design)."""

    def __init__(self, stacks_after_s: float | None = None) -> None:
        self.signalled = 0
        self.count = 0
        self.lifeline: Lifeline = Lifeline(None)
        self._next_check = 0.0
        self.stacks_after_s = stacks_after_s

    def install(self) -> None:
        signal.signal(signal.SIGINT, self._handler)
        signal.signal(signal.SIGTERM, self._handler)
        self.lifeline = tie_to_parent(signal.SIGTERM)
        protocol.channel()  # take the reports' pipe (if a runner gave one) before anything opens files

    def _handler(self, signum: int, _frame) -> None:
        if not self.signalled and self.stacks_after_s is not None:
            with contextlib.suppress(RuntimeError, ValueError):  # no stderr to write to
                faulthandler.dump_traceback_later(self.stacks_after_s, exit=False)
        self.signalled = self.signalled or signum
        self.count += 1

    @property
    def hurry(self) -> bool:
        return self.count >= 2

    def should_stop(self) -> bool:
        """A signal came, or (checked every CHECK_PERIOD_S) the runner that started us is gone."""
        if self.signalled:
            return True
        now = time.monotonic()
        if now >= self._next_check:
            self._next_check = now + CHECK_PERIOD_S
            if self.lifeline.parent_gone():
                print(
                    f"the runner (pid {self.lifeline.parent}) is gone; stopping", file=sys.stderr, flush=True
                )
                self.signalled = signal.SIGTERM
                self.count += 1
                return True
        return False


def spin_while(
    executor: Executor,
    node: Node | None,
    keep_going: Callable[[], bool],
    poll_s: float,
    *,
    wake_on: Sequence[GimbalNode] = (),
) -> None:
    """Spin ``executor`` while ``keep_going()``, checked at least every ``poll_s``; a node of
    ``wake_on`` that calls ``request_stop`` ends the spin at once.

    An EventsExecutor runs its own loop in C++ (``spin_until_future_complete``) until a future that a
    steady timer of ``node`` completes once ``keep_going()`` turns false: no Python runs between two
    callbacks. A loop of ``spin_once`` calls ran the Python condition, rclpy.ok()'s lock and the
    call into C++ once per message, ~20 times a step of a composed graph
    (bench/README.md, a composed step). The timer is what checks ``keep_going()`` while the graph steps:
    this rclpy's EventsExecutor returns from ``spin_until_future_complete(timeout_sec=...)`` at
    the timeout only once it is idle, and a stepping graph never is (checked: a two-node ping-pong
    kept a 0.1 s spin in it for good), so without the timer a SIGINT, SIGTERM or the runner's
    death would wait for the end of the run. Any other executor (or no ``node`` for the timer):
    ``spin_once``."""
    if node is None or isinstance(executor, Executor):
        while keep_going():
            executor.spin_once(timeout_sec=poll_s)
        return
    from rclpy.task import Future

    stopped = Future()

    def check() -> None:
        if not stopped.done() and not keep_going():
            stopped.set_result(True)

    timer = node.create_timer(poll_s, check, clock=steady_clock())
    for n in wake_on:
        n.on_stop_request = check
    try:
        while keep_going():
            executor.spin_until_future_complete(stopped, timeout_sec=poll_s)
            if stopped.done():
                break
    finally:
        for n in wake_on:
            n.on_stop_request = None
        node.destroy_timer(timer)


# How often a spinning node process looks at its stop flag (a signal's Python handler runs only
# then: the EventsExecutor's C++ loop runs no Python between callbacks). A stop at the end of a
# run waited half of it on average; the check is a timer callback (~20 µs), 50 a second.
STOP_POLL_S = 0.02


def spin_nodes(
    nodes: Sequence[GimbalNode],
    executor: Executor,
    stop: StopFlag,
    poll_s: float = STOP_POLL_S,
    before_finish: Callable[[], None] | None = None,
) -> int:
    """Spin until a signal or until any node asks to stop; run ``before_finish`` (e.g. a composed
    recorder's drain, while the nodes still exist); finalize every node; return the exit code."""
    for node in nodes:
        executor.add_node(node)
    try:
        spin_while(
            executor,
            nodes[0] if nodes else None,
            lambda: not stop.should_stop() and not any(n.stop_requested for n in nodes) and rclpy.ok(),
            poll_s,
            wake_on=nodes,
        )
        if before_finish is not None:
            # The nodes stop working first (a composed recorder's drain spins the executor, which
            # would otherwise go on stepping the graph); DDS still delivers what they sent.
            for node in nodes:
                executor.remove_node(node)
            before_finish()
    finally:
        for node in nodes:
            try:
                node.finish()
                node.report_counts()
            except Exception as exc:  # finalize the others regardless
                print(f"{node.get_name()}: error while finishing: {exc}", file=sys.stderr)
                node.exit_code = max(node.exit_code, 1)
    return max((n.exit_code for n in nodes), default=0)


def run_nodes(
    factories: Sequence[Callable[[], GimbalNode]],
    argv: Sequence[str] | None = None,
    *,
    executor_kind: str | None = None,
    attach: Callable[[Executor], Callable[[], None]] | None = None,
    stop: StopFlag | None = None,
) -> int:
    """Entry point body: init rclpy, build the nodes, spin, shut down cleanly, return the exit code.

    ``executor_kind`` overrides the nodes' ``executor`` parameter. ``attach(executor)`` is called
    once the executor exists (to add nodes that are not GimbalNodes, such as a composed recorder)
    and returns what to run when spinning stops, before the nodes finish. ``stop``: the process's
    stop flag (made here when not given), so that ``attach``'s code sees a second signal.

    Before anything starts: a ``--params-file`` that is missing or not a parameter file, and
    (once each node is built) a parameter given that the node does not declare, end the process
    with one line each and exit code 2 (``gimbal_common.ros.paramcheck``)."""
    args = list(sys.argv if argv is None else argv)
    problems = params_file_problems(args)  # rclpy would end these with a traceback
    if problems:
        for line in problems:
            print(f"error: {line}", file=sys.stderr)
        return 2
    stop = stop or StopFlag(stacks_after_s=STACKS_AFTER_STOP_S)
    stop.install()
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RCLError as exc:  # any other bad --ros-args argument
        print(f"error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    nodes: list[GimbalNode] = []
    code = 0
    try:
        for factory in factories:
            nodes.append(factory())
            problems = undeclared(nodes[-1]) + params_file_problems(args, [nodes[-1].get_name()])
            if problems:  # a misspelled parameter would otherwise run the node on its default
                raise NodeConfigError("; ".join(problems))
        if executor_kind is None:
            executor_kind = "events"
            for node in nodes:
                if node.has_parameter("executor"):
                    executor_kind = node.get_parameter("executor").value
        executor = make_executor(executor_kind)
        if len(nodes) == 1 and getattr(nodes[0], "mode", "") == "lockstep":
            # Every message of its steps goes through Fast DDS's threads. Not for realtime nodes
            # (they keep enter_realtime's policy) nor composed ones (their loop is in-process,
            # gimbal_common.ros.inprocess: nothing to gain, and paired runs showed none).
            scheduling.batch_middleware_threads()
        before_finish = attach(executor) if attach is not None else None
        code = spin_nodes(nodes, executor, stop, before_finish=before_finish)
        executor.shutdown()
    except NodeConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    finally:
        for node in nodes:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code


def exit_process(code: int) -> None:
    """End a node process with ``code`` once ``run_nodes`` has returned (every node finalized and
    destroyed, rclpy shut down): flush stdio and leave without the interpreter's teardown of every
    module, which took ~0.2 s (1 s on a loaded machine) of a stop that must end within 2 s."""
    leave_now(code)
