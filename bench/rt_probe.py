"""Realtime-mode jitter probe: arrival times of /clock and /gimbal/joint_states from a realtime plant.

Records the wall-clock arrival time (perf_counter) of each message for ``--duration`` seconds after
``--settle`` seconds, and prints one JSON line with the inter-arrival intervals (ns) per topic. The
intervals include DDS delivery and this probe's own scheduling, so their spread bounds the plant
timer's jitter from above.

    python bench/rt_probe.py --duration 3
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from gimbal_common.ros import qos, topics
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="s of arrivals to keep")
    parser.add_argument("--settle", type=float, default=1.0, help="s to skip after the first message")
    parser.add_argument("--timeout", type=float, default=30.0, help="s to wait for the first message")
    args = parser.parse_args(argv)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("bench_rt_probe")
    arrivals: dict[str, list[int]] = {topics.CLOCK: [], topics.JOINT_STATES: []}

    def on(topic: str):
        stamps = arrivals[topic]
        return lambda _msg: stamps.append(time.perf_counter_ns())

    node.create_subscription(Clock, topics.CLOCK, on(topics.CLOCK), qos.CLOCK)
    node.create_subscription(JointState, topics.JOINT_STATES, on(topics.JOINT_STATES), qos.LOOP)
    executor = EventsExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + args.timeout
    while not arrivals[topics.CLOCK] and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    if not arrivals[topics.CLOCK]:
        print(json.dumps({"error": "no /clock from the plant"}), flush=True)
        return 1
    t_settle = time.monotonic() + args.settle
    while time.monotonic() < t_settle:
        executor.spin_once(timeout_sec=0.1)
    for stamps in arrivals.values():
        stamps.clear()
    t_end = time.monotonic() + args.duration
    while time.monotonic() < t_end:
        executor.spin_once(timeout_sec=0.1)
    intervals = {t: [b - a for a, b in zip(s, s[1:], strict=False)] for t, s in arrivals.items()}
    print(json.dumps({"intervals_ns": intervals, "duration_s": args.duration}), flush=True)
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
