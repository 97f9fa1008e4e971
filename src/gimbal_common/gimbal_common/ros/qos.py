"""QoS profiles, chosen per topic role.

* Loop topics (commands, plant outputs, gyro, voltages, base motion) and /clock: RELIABLE, VOLATILE,
  KEEP_LAST(10000). The loop's own readers are never more than a step behind, but the recorder may
  lag on a loaded machine, and a reliable KEEP_LAST writer drops samples that a slow reader has not
  acknowledged once ``depth`` newer ones exist (measured: 34 of 3000 /clock samples lost at depth 100
  with the load average at 7 on 2 cores). 10000 samples (10 s at 1 kHz, ~3 MB a topic at most) let
  the recorder fall a whole paper run behind without loss; the runner checks the counts anyway.
  rclpy's time source subscribes to /clock with default QoS (reliable), which these writers match.
* A node's own loop subscriptions in realtime (``loop_reader``): RELIABLE, VOLATILE, KEEP_LAST(10).
  A realtime node acts on the latest sample; with the writers' depth a node that fell behind on a
  loaded machine worked through up to 10 s of stale samples, and its parameter services waited
  behind them (``gimbal-ws param`` against a 1 kHz graph timed out after 30 s). The writers keep
  their depth, so recorders still get everything. Lockstep readers keep LOOP: nothing may drop.
* /diagnostics: RELIABLE, KEEP_LAST(10), as diagnostic_updater publishes.
* /gimbal/lockstep/ready: RELIABLE, TRANSIENT_LOCAL: the start handshake (not recorded).
* The recorder subscribes RELIABLE with a deep history (see gimbal_ws.recording).
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from gimbal_common.ros import qos_spec
from gimbal_common.ros.qos_spec import LOOP_DEPTH, REALTIME_READER_DEPTH, QosSpec  # noqa: F401 (re-exported)


def profile(spec: QosSpec) -> QoSProfile:
    """The rclpy profile of a plain one (gimbal_common.ros.qos_spec: the numbers live there)."""
    return QoSProfile(
        history=HistoryPolicy[spec.history.upper()],
        depth=spec.depth,
        reliability=ReliabilityPolicy[spec.reliability.upper()],
        durability=DurabilityPolicy[spec.durability.upper()],
    )


LOOP = profile(qos_spec.LOOP)
CLOCK = profile(qos_spec.CLOCK)
# Lockstep start handshake: late joiners (the plant) must see every earlier "ready".
READY = profile(qos_spec.READY)
REALTIME_READER = profile(qos_spec.REALTIME_READER)


def loop_reader(mode: str) -> QoSProfile:
    """The profile a node subscribes to a loop topic with: LOOP in lockstep, REALTIME_READER in
    realtime."""
    return LOOP if mode == "lockstep" else REALTIME_READER


DIAGNOSTICS = profile(qos_spec.DIAGNOSTICS)
_PUBLISHED = {id(spec): p for spec, p in ((qos_spec.LOOP, LOOP), (qos_spec.CLOCK, CLOCK),
                                           (qos_spec.DIAGNOSTICS, DIAGNOSTICS))}  # fmt: skip


def of_topic(topic: str) -> QoSProfile:
    """The profile the graph's nodes publish ``topic`` with (the engine records the same)."""
    return _PUBLISHED[id(qos_spec.of_topic(topic))]
