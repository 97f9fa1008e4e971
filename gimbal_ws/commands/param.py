"""gimbal-ws param: list, get, set and dump a running node's ROS parameters (``ros2 param``).

``gimbal-ws param set controller elevation.outer.kp 0.2`` changes a gain at run time (the controller
applies it bumplessly or refuses it with a reason); ``get`` reads it; ``list`` names every parameter;
``dump`` prints (or ``-o FILE`` writes) a ROS 2 parameter file that the node accepts back with
``--params-file``. Uses the node's standard parameter services, so it works on any ROS 2 node:
through the domain's graph daemon when one serves (``gimbal-ws up`` runs one; its parameter
clients stay matched from call to call), else from a node of this process (``--no-daemon``).

Why a call took 5.5-7.4 s before (measured with cProfile on this 2-core machine): the import of
rosidl_generator_py's code generator by every message module (2.7 s under load; see
``gimbal_ws.live.rosimport``), the type-description service of the probe's own node (service_msgs and
numpy: 3.2 s), and every command module of the CLI (matplotlib: 5 s of CPU under load) were imported
for nothing; then a direct call cost ~0.4 s of CPU, and most of its wall time was discovery and the
matching of the service clients, which the daemon has done already.
"""

from __future__ import annotations

import argparse
import sys
import time

from gimbal_ws.commands import options as opt
from gimbal_ws.common.errors import UserError

HELP = "list, get, set or dump parameters of a running node (the ros2 param of this venv)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from gimbal_ws.live.probe import add_no_daemon

    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)

    def action(name: str, text: str) -> argparse.ArgumentParser:
        a = sub.add_parser(name, help=text, description=text)
        a.add_argument("node", help="node name, e.g. controller or /controller")
        opt.add_timeout(a, "to wait for the node")
        add_no_daemon(a)
        return a

    action("list", "the names of a node's parameters")
    get = action("get", "a parameter's value")
    get.add_argument("name", help="parameter name, e.g. elevation.outer.kp")
    setp = action("set", "set a parameter (refused with the node's reason if it may not change)")
    setp.add_argument("name", help="parameter name, e.g. elevation.outer.kp")
    setp.add_argument("value", help="new value as YAML: 0.2, [1.0, 2.0], true, traditional")
    dump = action("dump", "every parameter as a ROS 2 parameter file (--params-file accepts it back)")
    dump.add_argument("-o", "--output", help="write the file here instead of printing it")


def run(args: argparse.Namespace) -> int:
    from gimbal_ws.live.params import node_path
    from gimbal_ws.live.probe import leave, use_daemon

    node_name = node_path(args.node)
    action = {"list": _list, "get": _get, "set": _set, "dump": _dump}[args.action]
    if use_daemon(args):
        from gimbal_ws.live import daemon_link

        try:
            with daemon_link.connect() as link:
                return leave(action(daemon_link.DaemonParams(link, node_name, args.timeout), args))
        except daemon_link.NoDaemon:
            pass  # none serves (or it left meanwhile): ask from here
    return leave(_direct(node_name, args, action))


def _direct(node_name: str, args: argparse.Namespace, action) -> int:
    from gimbal_ws.live import ros_libraries

    ros_libraries.ensure()
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter_client import AsyncParameterClient

    from gimbal_ws.live.discovery import Graph
    from gimbal_ws.live.params import ParameterAsker
    from gimbal_ws.live.probe import graph_snapshot, probe_node

    with probe_node("_gimbal_ws_param") as node:
        executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)

        def wait(future, span: float) -> bool:
            executor.spin_until_future_complete(future, timeout_sec=span)
            return future.done()

        def graph() -> Graph:  # as heard so far (complete: every node named and publishing)
            nodes, topics, complete = graph_snapshot(node, closed_loop=False)
            return Graph(nodes, topics, complete, time.monotonic() - started)

        started = time.monotonic()
        client = AsyncParameterClient(node, node_name)
        asker = ParameterAsker(client, node_name, args.timeout, wait, graph=graph)
        asker.ready()
        return action(asker, args)


def _list(asker, args) -> int:
    names = asker.names()
    print(f"{asker_name(asker)}:")
    for name in names:
        print(f"  {name}")
    return 0


def asker_name(asker) -> str:
    return getattr(asker, "who", None) or asker.node


def _get(asker, args) -> int:
    from gimbal_ws.live.params import TYPE_LABELS

    values = asker.get([args.name])
    if not values or values[0][0] not in TYPE_LABELS:
        _require_declared(asker, args.name)
        print(f"Parameter not set: {args.name}")
        return 1
    kind, value = values[0]
    print(f"{TYPE_LABELS[kind]}: {value}")
    return 0


def _set(asker, args) -> int:
    import yaml

    from gimbal_common import yamltext

    try:
        value = yamltext.load(args.value)
    except yaml.YAMLError as exc:
        raise UserError(f"{args.name}: value {args.value!r} is not valid YAML: {exc}") from exc
    successful, reason = asker.set(args.name, value)
    if successful:
        print("Set parameter successful")
        return 0
    _require_declared(asker, args.name)
    print(f"Setting parameter failed: {reason}")
    return 1


def _require_declared(asker, name: str) -> None:
    """A ``UserError`` naming ``name`` and the nearest declared parameters, unless the node declares it
    (rclpy's own answer names no parameter: "Invalid access to undeclared parameter(s): []")."""
    from gimbal_ws.live.params import did_you_mean

    declared = asker.names()
    if name not in declared:
        who = asker_name(asker)
        raise UserError(
            f"{who} has no parameter {name!r}{did_you_mean(name, declared)} "
            f"(`gimbal-ws param list {who}` names its {len(declared)})"
        )


def _dump(asker, args) -> int:
    from gimbal_common import yamltext
    from gimbal_ws.live.params import TYPE_LABELS

    names = asker.names()
    values = asker.get(names)
    params = {n: v for n, (kind, v) in zip(names, values, strict=True) if kind in TYPE_LABELS}
    text = yamltext.dump({asker_name(asker): {"ros__parameters": params}}, sort_keys=True)
    if args.output:
        with open(args.output, "w") as f:
            f.write(text)
    else:
        sys.stdout.write(text)
    return 0
