"""The recorder's throughput alone: M topics x N messages from one publisher process into a
``RecorderNode`` (composed in this process, as ``gimbal_ws.recording.recorder_node`` runs it).

``rec`` records until it has every message and prints one JSON line: wall and CPU seconds from the
first to the last message. ``pub`` waits until the recorder matched every topic, publishes N rounds
(one JointState per topic per round, reliable KEEP_ALL so nothing is dropped), then waits for SIGINT.

    python bench/recorder_throughput.py rec --topics 11 --n 2000 --out /tmp/bag
    python bench/recorder_throughput.py pub --topics 11 --n 2000
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from pathlib import Path

import rclpy
from gimbal_common.ros import wire
from rclpy.experimental import EventsExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

PUB_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def record(out: Path, total: int, timeout: float) -> int:
    from gimbal_ws.recording.recorder_node import DEFAULT_EXCLUDE, RecorderNode

    node = RecorderNode(out, {}, poll_period_s=0.05, exclude=(*DEFAULT_EXCLUDE, "/diagnostics"))
    executor = EventsExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + timeout
    first_wall = first_cpu = None
    n = 0
    while n < total and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
        n = sum(c for t, c in node.counts().items() if t.startswith("/bench/"))
        if n and first_wall is None:
            first_wall, first_cpu = time.perf_counter(), time.process_time()
    wall = time.perf_counter() - first_wall if first_wall is not None else float("nan")
    cpu = time.process_time() - first_cpu if first_cpu is not None else float("nan")
    t0 = time.perf_counter()
    counts = node.close()
    close_s = time.perf_counter() - t0
    node.destroy_node()
    rclpy.try_shutdown()
    result = {"received": n, "expected": total, "wall_s": wall, "cpu_s": cpu, "close_s": close_s}
    print(json.dumps(result | {"counts": counts}), flush=True)
    return 0 if n == total else 1


def publish(n_topics: int, n: int, timeout: float) -> int:
    node = rclpy.create_node("bench_rec_pub")
    pubs = [node.create_publisher(JointState, f"/bench/t{i}", PUB_QOS) for i in range(n_topics)]
    deadline = time.monotonic() + timeout
    while any(p.get_subscription_count() < 1 for p in pubs):
        if time.monotonic() > deadline:
            print(json.dumps({"error": "the recorder never matched"}), flush=True)
            return 1
        time.sleep(0.02)
    t0 = time.perf_counter()
    for k in range(n):
        msg = wire.joint_states(k * 1_000_000, (0.1, 0.2), (0.3, 0.4), (0.5, 0.6))
        for p in pubs:
            p.publish(msg)
    print(json.dumps({"publish_s": time.perf_counter() - t0}), flush=True)
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    while not stop:  # stay alive: reliable delivery of what is queued needs the writer
        time.sleep(0.05)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("role", choices=("rec", "pub"))
    parser.add_argument("--topics", type=int, default=11)
    parser.add_argument("--n", type=int, default=2000, help="messages per topic")
    parser.add_argument("--out", type=Path, help="rec: bag directory to create")
    parser.add_argument("--timeout", type=float, default=60.0)
    args = parser.parse_args(argv)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    if args.role == "rec":
        if args.out is None:
            parser.error("rec needs --out")
        return record(args.out, args.topics * args.n, args.timeout)
    try:
        return publish(args.topics, args.n, args.timeout)
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
