"""gimbal-ws node list: the nodes of the ROS domain, one fully qualified name a line (``ros2 node list``).

Asked of the domain's graph daemon when one serves (``gimbal-ws up`` runs one), else discovered in
this process (``--no-daemon`` always does).
"""

from __future__ import annotations

import argparse
import sys

HELP = "list the nodes in the ROS domain (the ros2 node list of this venv)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    from gimbal_ws.live.probe import add_no_daemon, add_spin_time

    ls = sub.add_parser("list", help="the nodes in the ROS domain", description="the nodes in the ROS domain")
    add_spin_time(ls)
    add_no_daemon(ls)


def run(args: argparse.Namespace) -> int:
    from gimbal_ws.live.probe import leave, settled

    graph = settled(args)
    for name, namespace in graph.nodes:
        print(f"{namespace.rstrip('/')}/{name}")
    note = graph.note("nodes")
    if note:
        print(f"gimbal-ws node list: {note}", file=sys.stderr)
    return leave(0)
