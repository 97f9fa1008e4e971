"""QoS profiles, chosen per topic role.

* Loop topics (commands, plant outputs, gyro, voltages, base motion): RELIABLE, VOLATILE, KEEP_LAST
  with a depth far beyond the one or two steps that are ever in flight in lockstep, so nothing is
  dropped; in realtime mode late samples are superseded anyway and the depth only bounds memory.
* /clock: RELIABLE, KEEP_LAST(100): rclpy's time source subscribes to /clock with default QoS
  (reliable, depth 10), which a reliable writer matches.
* /diagnostics: RELIABLE, KEEP_LAST(10), as diagnostic_updater publishes.
* /gimbal/lockstep/ready: RELIABLE, TRANSIENT_LOCAL: the start handshake (not recorded).
* The recorder subscribes RELIABLE with a deep history (see gimbal_ws.recording).
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LOOP_DEPTH = 1000

LOOP = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=LOOP_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
CLOCK = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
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
DIAGNOSTICS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
