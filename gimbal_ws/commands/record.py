"""gimbal-ws record: record topics of a running graph into one bag (``ros2 bag record``).

Every topic by default (``TOPICS...`` to choose), in the runner's format (rosbag2 directory with one
MCAP: ``ros2msg`` schemas, CDR as received, /tf, /tf_static and /robot_description derived from the
joint states). It says ``subscribed to TOPIC`` once it listens and ``receiving TOPIC`` once the
first message of TOPIC is in. Ctrl-C (or SIGTERM) stops it: it takes every message that had arrived
before the stop (a recorder behind a fast graph holds thousands in its readers; at most
STOP_DRAIN_MAX_S, a second Ctrl-C cuts it short), finalizes the bag and prints the per-topic counts.
Exit 1 when nothing at all came (each topic asked for that had no message is named: a wrong
ROS_DOMAIN_ID, no graph up) or when the drain's bound stopped it before every arrived message was
taken; 0 otherwise.
Log and publish times are each message's header stamp (the plant's simulation time), else the
receive time.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from gimbal_ws.commands import options as opt
from gimbal_ws.common.errors import UserError

STOP_DRAIN_MAX_S = 20.0  # the backlog taken at Ctrl-C (bounded: a live graph keeps publishing)
STOP_QUIET_S = 0.5  # a topic with nothing new for this long has nothing left to take

HELP = "record topics of a running graph to a bag directory (the ros2 bag record of this venv)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("topics", nargs="*", metavar="TOPIC", help="topics to record (default: every topic)")
    opt.add_out(p, "bag directory to create (default rosbag2_<date>-<time>, as ros2 bag)", short=True)
    p.add_argument("--no-tf", action="store_true", help="do not derive /tf, /tf_static, /robot_description")


def run(args: argparse.Namespace) -> int:
    out = args.out or Path(time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S"))
    if out.exists():
        raise UserError(f"{out} exists: choose another --out (a bag directory holds one recording)")
    for topic in args.topics:
        if not topic.startswith("/"):
            raise UserError(f"topic {topic!r}: expected an absolute name such as /gimbal/los_rate")

    from gimbal_ws.live import rosimport

    rosimport.install()
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from gimbal_ws.common.interrupt import RunStop
    from gimbal_ws.recording.recorder_node import RecorderNode, drain_arrived

    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    # SIGINT/SIGTERM: the stop (its time on the receive clock, rmw's received_timestamp), again: hurry
    with RunStop(said=None).installed() as stop:
        node = RecorderNode(
            out,
            {"run": {"recorded_by": "gimbal-ws record", "topics": " ".join(args.topics) or "all"}},
            node_name="gimbal_ws_record",
            include=args.topics or None,
            derive_tf=not args.no_tf,
            context=context,
            arrivals=True,
        )
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        print(f"recording to {out} (Ctrl-C to stop)", flush=True)
        announced: set[str] = set()
        receiving: set[str] = set()
        try:
            while not stop.requested.is_set():
                executor.spin_once(timeout_sec=0.1)
                for topic in sorted(node.subscribed - announced):
                    print(f"subscribed to {topic}", flush=True)
                announced |= node.subscribed
                arrived = {t for t, n in node.counts().items() if n}
                for topic in sorted(arrived - receiving):  # the user sees that something comes
                    print(f"receiving {topic}", flush=True)
                receiving |= arrived
            print("stopping: taking what had arrived (Ctrl-C again to stop at once)", flush=True)
            done = drain_arrived(
                node, executor, stop.requested_ns, STOP_QUIET_S, STOP_DRAIN_MAX_S, give_up=stop.hurry.is_set
            )
            if not done:
                print("stopped before every message that had arrived was taken", flush=True)
            cut = not done and not stop.hurry.is_set()  # its bound, not the user's second Ctrl-C
        finally:
            counts = node.close()
            node.destroy_node()
            context.try_shutdown()
    for topic, n in sorted(counts.items()):
        print(f"{topic}: {n} messages")
    print(f"bag: {out}")
    from gimbal_ws.live.discovery import domain_label

    domain = domain_label()
    for topic in args.topics:
        if not counts.get(topic):
            print(f"{topic}: no message came (no publisher of it in ROS domain {domain}?)", file=sys.stderr)
    if not any(counts.values()):
        print(f"gimbal-ws record: nothing recorded: no message came in ROS domain {domain}", file=sys.stderr)
        return 1
    return 1 if cut else 0
