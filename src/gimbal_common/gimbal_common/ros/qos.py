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

LOOP_DEPTH = 10000

LOOP = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=LOOP_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
CLOCK = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=LOOP_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# Lockstep start handshake: late joiners (the plant) must see every earlier "ready".
READY = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
REALTIME_READER_DEPTH = 10
REALTIME_READER = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=REALTIME_READER_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def loop_reader(mode: str) -> QoSProfile:
    """The profile a node subscribes to a loop topic with: LOOP in lockstep, REALTIME_READER in
    realtime."""
    return LOOP if mode == "lockstep" else REALTIME_READER


DIAGNOSTICS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def of_topic(topic: str) -> QoSProfile:
    """The profile the graph's nodes publish ``topic`` with (the engine records the same)."""
    from gimbal_common.ros import topics

    if topic == topics.CLOCK:
        return CLOCK
    if topic == topics.DIAGNOSTICS:
        return DIAGNOSTICS
    return LOOP
