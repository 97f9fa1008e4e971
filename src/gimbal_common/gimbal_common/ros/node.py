"""GimbalNode: the base of every node of the graph: raw subscriptions read by ``wire``, counted
publishers, /diagnostics (``diagnostics``), faults (``node_faults``), in-process delivery
(``inprocess``), and asking the process to stop with an exit code (``process`` runs it)."""

from __future__ import annotations

import contextlib
from collections import Counter
from collections.abc import Callable

from rclpy.node import Node

from gimbal_common import protocol
from gimbal_common.ros import scheduling, wire
from gimbal_common.ros.diagnostics import NodeDiagnostics, Status
from gimbal_common.ros.hygiene import InputGuard
from gimbal_common.ros.inprocess import LocalPublishing
from gimbal_common.ros.node_faults import NodeFaults
from gimbal_common.ros.private_run import is_private
from gimbal_common.ros.typesupport import skip_generator

__all__ = ["GimbalNode", "Status"]


class _NoParameterEvents:
    """rclpy's /parameter_events publisher of a node of a private run (``private_run``): what it
    is given goes nowhere."""

    def publish(self, _msg) -> None:
        return None


class GimbalNode(NodeDiagnostics, NodeFaults, LocalPublishing, Node):
    """A node that can ask the process to stop, with an exit code."""

    def __init__(self, name: str, **kwargs) -> None:
        skip_generator()  # before the first type support is imported (Node's parameter events)
        private = is_private()  # no parameter services, no /parameter_events
        if private:
            kwargs.setdefault("start_parameter_services", False)
        super().__init__(name, **kwargs)
        # rclpy has no option for it: its publisher is replaced (Node.set_parameters uses it); an
        # rclpy without that attribute keeps publishing them, as any run outside the runner does
        if private and getattr(self, "_parameter_event_publisher", None) is not None:
            self.destroy_publisher(self._parameter_event_publisher)
            self._parameter_event_publisher = _NoParameterEvents()
        self.stop_requested = False
        self.exit_code = 0
        self.sent: Counter[str] = Counter()
        self.publishers_by_topic: dict[str, object] = {}
        self.subscribed_topics: list[str] = []  # what this node announces it reads (lockstep start)
        # (topic, its CDR reader, its reader of the decoded tuple: gimbal_common.ros.inprocess)
        self.raw_readers: list[tuple[str, Callable[[bytes], None], Callable[[tuple], None]]] = []
        self.local_inputs: set[str] = set()  # topics fed in-process (gimbal_common.ros.inprocess)
        self._dds_publish: dict[str, Callable[[object], None]] = {}
        self.guard = InputGuard(self)
        self.exit_when_done = False  # set by declare_timing: by hand with a duration
        self.run_started = False  # an input arrived (or a realtime timer fired): announcing is over
        self.faults: list = []  # set by parameters.declare_faults, with fault_role
        self.fault_role = ""
        self._faults_active: tuple = ()  # the faults this node applies, active at its latest step
        self.on_stop_request: Callable[[], None] | None = None  # set while spin_while spins

    def follow_plant_clock(self, mode: str) -> None:
        """Realtime: run on the plant's /clock (``use_sim_time`` true) unless ``use_sim_time`` was
        given on the command line or in a parameter file. Every stamp of the graph is then the
        plant's simulation time, also this node's own (its /diagnostics, a realtime gyro's
        samples, the base motion's timer): started by hand on the wall clock, they made a
        recording span ~57 years. Lockstep stamps are step times and need no clock. Call it before
        creating timers on the node's clock."""
        from rclpy.parameter import Parameter

        if mode == "realtime" and "use_sim_time" not in self._parameter_overrides:
            self.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, True)])

    def wire_subscription(self, msg_type, topic: str, callback: Callable[[tuple], None], qos_profile):
        """A raw subscription whose CDR ``gimbal_common.ros.wire`` reads into the tuple ``callback``
        gets: no message object is built (bench/: rclpy's conversion to Python objects was most of a
        node's CPU). A buffer that does not decode is refused and counted like any bad input."""
        read = wire.READERS[f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"]
        refuse = self.guard.refuse

        def on_raw(data: bytes) -> None:
            self.run_started = True
            try:
                values = read(data)
            except wire.WireError as exc:
                refuse(topic, str(exc))
                return
            callback(values)

        def take(values: tuple) -> None:  # in-process: the tuple the sender's bytes decode to
            self.run_started = True
            callback(values)

        local = self.local_inputs

        def on_dds(data: bytes) -> None:
            if topic not in local:  # fed in-process, it has this message already (inprocess)
                on_raw(data)

        self.subscribed_topics.append(topic)
        self.raw_readers.append((topic, on_raw, take))
        return self.create_subscription(msg_type, topic, on_dds, qos_profile, raw=True)

    def counted_publisher(self, msg_type, topic: str, qos_profile):
        """A publisher whose messages are counted per topic (the runner checks them against the
        recorder's counts: in lockstep nothing may be lost). Its ``publish_wired(wired)`` publishes
        a ``wire.*_wired`` message (its bytes; in-process readers take its decoded tuple)."""
        pub = self.create_publisher(msg_type, topic, qos_profile)
        raw_publish = pub.publish
        sent = self.sent

        def publish(msg) -> None:
            raw_publish(msg)
            sent[topic] += 1

        def publish_wired(wired: wire.Wired) -> None:
            raw_publish(wired[0])
            sent[topic] += 1

        pub.publish = publish
        pub.publish_wired = publish_wired
        self.publishers_by_topic[topic] = pub
        self._dds_publish[topic] = raw_publish
        return pub

    def report_counts(self) -> None:
        """Report the per-topic publish counts to the runner (``protocol.Sent``)."""
        protocol.emit(protocol.Sent(self.get_name(), dict(self.sent)))

    def run_done(self) -> None:
        """The node has published the last message of its bounded run. Started by hand
        (``exit_when_done``), it exits 0 once its subscribers acknowledged what it sent (1 s at
        most per publisher); under the runner it waits to be stopped in order."""
        if not self.exit_when_done:
            return
        from rclpy.duration import Duration

        for pub in self.publishers_by_topic.values():
            with contextlib.suppress(Exception):  # best effort: the node exits regardless
                pub.wait_for_all_acked(Duration(seconds=1.0))
        self.get_logger().info("duration done: exiting")
        self.request_stop(0)

    def enter_realtime(self, priority: int) -> str:
        """SCHED_FIFO ``priority`` for this node's process (``scheduling.enter_realtime``; 0: normal),
        logged; returns the policy that runs, as a phrase."""
        policy = scheduling.enter_realtime(priority)
        if policy.startswith(scheduling.NORMAL) and priority:
            self.get_logger().warn(f"realtime_priority {priority}: {policy}")
        elif priority:
            self.get_logger().info(f"running at {policy}")
        return policy

    def request_stop(self, exit_code: int = 0) -> None:
        self.stop_requested = True
        self.exit_code = max(self.exit_code, exit_code)
        if self.on_stop_request is not None:  # spin_while: end the executor's own loop now
            self.on_stop_request()

    def finish(self) -> None:
        """Called once before the node is destroyed (flush files, publish a last status)."""
