"""Every node of the graph and the recorder in one process, on one executor (``--composed``).

Started by the runner as ``python -m gimbal_ws.graph.composed --params-dir DIR --out BAG``; each node
reads its own parameter file from DIR, exactly as the separate processes do. ``gimbal-ws up
--composed`` starts it without ``--out`` (no recorder here: ``up --record`` records over DDS, as
from the processes of one per node), its nodes given either DIR or ``--node NAME=FILE,...`` (their
packages' parameter files) and ``--set NAME:=VALUE`` for every node (the mode). On SIGINT/SIGTERM
the recorder drains what is in flight (``recording.recorder_node.drain``: the runner's expected counts,
or ``DRAIN_S`` of quiet; a second signal cuts it short), then the bag is finalized and the process
exits 0. Tied to the runner like every node (``gimbal_common.ros.lifeline``).

The nodes hand each other their messages in-process (``gimbal_common.ros.inprocess``: the same CDR
bytes, delivered from the executor, DDS only for subscribers outside the process) and hand the
recorder every message they publish (``RecorderNode.local_sink``). In real time the recorder's
bag is written by a process of its own (``gimbal_ws.recording.writer_process``): its chunks' records
and compression took 2-5 ms of the graph's one thread every ~200 steps (docs/realtime.md).
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from collections.abc import Callable
from pathlib import Path

from gimbal_common.ros import ports
from gimbal_common.ros.inprocess import LocalDelivery
from gimbal_common.ros.process import StopFlag, exit_process, run_nodes

from gimbal_common import protocol
from gimbal_ws.graph.launch import node_class, ros_args
from gimbal_ws.recording.recorder_node import DRAIN_MAX_S, DRAIN_S, RecorderNode, drain, stop_drain_s

# Every node class of the table, imported with this module (the fork server preloads it).
NODE_CLASSES = {role: node_class(role) for role in ports.NODES}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Run the gimbal graph and its recorder in one process.")
    parser.add_argument("--params-dir", type=Path, help="one NAME.yaml per node")
    parser.add_argument(
        "--node", action="append", default=[], metavar="NAME=FILE,...", help="a node and its parameter files"
    )
    parser.add_argument("--set", action="append", default=[], metavar="NAME:=VALUE", help="for every node")
    parser.add_argument("--out", type=Path, help="the recording (none: no recorder in this process)")
    parser.add_argument("--metadata-json", type=Path)
    parser.add_argument("--executor", default="events")
    parser.add_argument("--expect", type=Path, help="JSON {topic: count}: at stop, drain until recorded")
    parser.add_argument("--closing-metadata-json", type=Path, help="more metadata records, read at stop")
    args = parser.parse_args(argv)
    metadata = json.loads(args.metadata_json.read_text()) if args.metadata_json else {}
    nodes: list = []  # the graph's nodes, once run_nodes has built them

    def built(node):
        nodes.append(node)
        return node

    factories = []
    for name, files in node_files(args.params_dir, args.node).items():
        cls = NODE_CLASSES[ports.role_of(name)]
        cli = ros_args(files, args.set)
        factories.append(lambda cls=cls, name=name, cli=cli: built(cls(name, cli_args=cli)))
    recorded: list[dict[str, int]] = []  # the recorder's counts, once it has drained and closed
    stop = StopFlag()

    def attach(executor) -> Callable[[], None]:
        # The nodes hand each other what they publish (gimbal_common.ros.inprocess: no DDS between
        # them) and hand the recorder all of it (RecorderNode.local_sink): no DDS delivery and no
        # callback per recorded message, and nothing for the plant's start to wait for.
        delivery = LocalDelivery(executor)
        if args.out is None:  # up --composed: whoever records does it over DDS
            delivery.connect(nodes)
            return delivery.close
        local = Counter(topic for node in nodes for topic in node.publishers_by_topic)
        # real time: the bag is written by a process of its own (no chunk work between the ticks)
        realtime = metadata.get("run", {}).get("time_mode") == "realtime"
        recorder = RecorderNode(args.out, metadata, local_topics=local, own_process=realtime)
        delivery.connect(nodes, record=recorder.local_sink, recorded=recorder.local_topics)
        executor.add_node(recorder)

        def drain_and_close() -> None:
            delivery.close()  # the graph steps no further; the recorder has every message already
            expected = json.loads(args.expect.read_text()) if args.expect and args.expect.exists() else None
            # within the runner's grace (the runner dead: its 2 s)
            max_s = stop_drain_s(expected, DRAIN_MAX_S, stop.lifeline.parent_gone())
            drain(recorder, executor, expected, quiet_s=DRAIN_S, max_s=max_s, give_up=lambda: stop.hurry)
            recorder.add_closing_metadata(args.closing_metadata_json)
            recorded.append(recorder.close())
            recorder.destroy_node()

        return drain_and_close

    code = run_nodes(factories, [], executor_kind=args.executor, attach=attach, stop=stop)
    if recorded:
        protocol.emit(protocol.Recorded(recorded[0]))
    return code


def node_files(params_dir: Path | None, nodes: list[str]) -> dict[str, list[Path]]:
    """Each node's parameter files: ``params_dir``'s NAME.yaml, then each ``NAME=FILE,...``."""
    files: dict[str, list[Path]] = {}
    if params_dir is not None:
        files = {f.stem: [f] for f in sorted(params_dir.glob("*.yaml"))}
    for item in nodes:
        name, _, paths = item.partition("=")
        files[name] = [Path(f) for f in paths.split(",") if f]
    return files


if __name__ == "__main__":
    exit_process(main())
