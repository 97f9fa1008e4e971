"""gimbal-ws node list: the nodes of the ROS domain, one fully qualified name a line (``ros2 node list``)."""

from __future__ import annotations

import argparse
import sys

HELP = "list the nodes in the ROS domain (the ros2 node list of this venv)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    from gimbal_ws.live.probe import add_spin_time

    ls = sub.add_parser("list", help="the nodes in the ROS domain", description="the nodes in the ROS domain")
    add_spin_time(ls)


def run(args: argparse.Namespace) -> int:
    from gimbal_ws.live.probe import leave, probe_node, settled_graph

    with probe_node() as node:
        graph = settled_graph(node, args.spin_time)
    for name, namespace in graph.nodes:
        print(f"{namespace.rstrip('/')}/{name}")
    note = graph.note("nodes")
    if note:
        print(f"gimbal-ws node list: {note}", file=sys.stderr)
    return leave(0)
