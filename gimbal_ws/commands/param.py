"""gimbal-ws param: list, get, set and dump a running node's ROS parameters (``ros2 param``).

``gimbal-ws param set controller elevation.outer.kp 0.2`` changes a gain at run time (the controller
applies it bumplessly or refuses it with a reason); ``get`` reads it; ``list`` names every parameter;
``dump`` prints (or ``-o FILE`` writes) a ROS 2 parameter file that the node accepts back with
``--params-file``. Uses the node's standard parameter services, so it works on any ROS 2 node.

Why a call took 5.5-7.4 s before (measured with cProfile on this 2-core machine): the import of
rosidl_generator_py's code generator by every message module (2.7 s under load; see
``gimbal_ws.live.rosimport``), the type-description service of the probe's own node (service_msgs and
numpy: 3.2 s), and every command module of the CLI (matplotlib: 5 s of CPU under load) were imported
for nothing; now a call costs ~0.4 s of CPU.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time

from gimbal_ws.commands.argtypes import positive_float
from gimbal_ws.errors import RunFailed, UserError

# An unanswered request is sent again after these waits (the last one repeats), see _wait.
ATTEMPT_S = (0.25, 0.5, 1.0)
HELP = "list, get, set or dump parameters of a running node (the ros2 param of this venv)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)

    def action(name: str, text: str) -> argparse.ArgumentParser:
        a = sub.add_parser(name, help=text, description=text)
        a.add_argument("node", help="node name, e.g. controller or /controller")
        a.add_argument(
            "--timeout", type=positive_float, default=5.0, help="s to wait for the node (default 5)"
        )
        return a

    action("list", "the names of a node's parameters")
    get = action("get", "a parameter's value")
    get.add_argument("name", help="parameter name, e.g. elevation.outer.kp")
    setp = action("set", "set a parameter (refused with the node's reason if it may not change)")
    setp.add_argument("name", help="parameter name, e.g. elevation.outer.kp")
    setp.add_argument("value", help="new value as YAML: 0.2, [1.0, 2.0], true, traditional")
    dump = action("dump", "every parameter as a ROS 2 parameter file (--params-file accepts it back)")
    dump.add_argument("-o", "--output", help="write the file here instead of printing it")


def _type_label(value) -> str:
    from rcl_interfaces.msg import ParameterType

    return {
        ParameterType.PARAMETER_BOOL: "Boolean value is",
        ParameterType.PARAMETER_INTEGER: "Integer value is",
        ParameterType.PARAMETER_DOUBLE: "Double value is",
        ParameterType.PARAMETER_STRING: "String value is",
        ParameterType.PARAMETER_BYTE_ARRAY: "Byte values are",
        ParameterType.PARAMETER_BOOL_ARRAY: "Boolean values are",
        ParameterType.PARAMETER_INTEGER_ARRAY: "Integer values are",
        ParameterType.PARAMETER_DOUBLE_ARRAY: "Double values are",
        ParameterType.PARAMETER_STRING_ARRAY: "String values are",
    }.get(value.type, "Parameter not set")


def run(args: argparse.Namespace) -> int:
    from gimbal_ws.live.probe import leave, probe_node

    node_name = args.node if args.node.startswith("/") else f"/{args.node}"
    with probe_node("gimbal_ws_param") as node:
        client = _client(node, node_name, args.timeout)
        code = {"list": _list, "get": _get, "set": _set, "dump": _dump}[args.action](node, client, args)
    return leave(code)


def _client(node, node_name: str, timeout: float):
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(node, node_name)
    if not client.wait_for_services(timeout_sec=timeout):
        raise RunFailed(f"node {node_name} not found in ROS domain (is it running, same ROS_DOMAIN_ID?)")
    from rclpy.executors import SingleThreadedExecutor

    client.node_name = node_name
    client.timeout = timeout
    client.executor = SingleThreadedExecutor(context=node.context)
    client.executor.add_node(node)
    return client


def _wait(node, client, request):
    """The answer to ``request()`` (a function that sends it and returns its future). A request
    sent just after discovery can go unanswered (the service may not have matched this client's
    response reader yet, and the response is then sent to nobody), so an unanswered request is sent
    again after ATTEMPT_S (soon at first: a lost first request used to cost a whole second; then
    less often, for a node that is merely slow to answer), until ``--timeout``; every request here
    may be repeated safely."""
    deadline = time.monotonic() + client.timeout
    for attempt in itertools.count():
        future = request()
        wait = min(ATTEMPT_S[min(attempt, len(ATTEMPT_S) - 1)], max(deadline - time.monotonic(), 0.0))
        client.executor.spin_until_future_complete(future, timeout_sec=wait)
        if future.done():
            return future.result()
        future.cancel()
        if time.monotonic() >= deadline:
            raise RunFailed(f"{client.node_name} did not answer within {client.timeout} s")


def _names(node, client) -> list[str]:
    return sorted(_wait(node, client, lambda: client.list_parameters([], 0)).result.names)


def _list(node, client, args) -> int:
    names = _names(node, client)
    print(f"{client.node_name}:")
    for name in names:
        print(f"  {name}")
    return 0


def _get(node, client, args) -> int:
    from rclpy.parameter import parameter_value_to_python

    value = _wait(node, client, lambda: client.get_parameters([args.name])).values
    if not value or value[0].type == 0:
        print(f"Parameter not set: {args.name}")
        return 1
    print(f"{_type_label(value[0])}: {parameter_value_to_python(value[0])}")
    return 0


def _set(node, client, args) -> int:
    import yaml
    from rclpy.parameter import Parameter

    try:
        value = yaml.safe_load(args.value)
    except yaml.YAMLError as exc:
        raise UserError(f"{args.name}: value {args.value!r} is not valid YAML: {exc}") from exc
    try:
        param = Parameter(args.name, value=value)
    except (TypeError, ValueError) as exc:
        raise UserError(f"{args.name}: value {args.value!r} is not a ROS parameter value: {exc}") from exc
    result = _wait(node, client, lambda: client.set_parameters([param])).results[0]
    if result.successful:
        print("Set parameter successful")
        return 0
    print(f"Setting parameter failed: {result.reason}")
    return 1


def _dump(node, client, args) -> int:
    import yaml
    from rclpy.parameter import parameter_value_to_python

    names = _names(node, client)
    values = _wait(node, client, lambda: client.get_parameters(names)).values
    params = {n: parameter_value_to_python(v) for n, v in zip(names, values, strict=True) if v.type != 0}
    text = yaml.safe_dump({client.node_name: {"ros__parameters": params}}, sort_keys=True)
    if args.output:
        with open(args.output, "w") as f:
            f.write(text)
    else:
        sys.stdout.write(text)
    return 0
