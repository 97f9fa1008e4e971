"""gimbal-ws param: get or set a running node's ROS parameters (the ``ros2 param`` of this venv).

``gimbal-ws param controller elevation.outer.kp=0.2`` sets a gain at run time (the controller applies
it bumplessly or refuses it with a reason); ``gimbal-ws param controller elevation.outer.kp`` reads it.
Uses the node's standard parameter services, so it works on any ROS 2 node in the same domain.
"""

from __future__ import annotations

import argparse

from gimbal_ws.commands.argtypes import positive_float
from gimbal_ws.errors import RunFailed, UserError

HELP = "get or set parameters of a running node (e.g. change a gain at run time)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("node", help="node name, e.g. controller or /controller")
    p.add_argument(
        "items", nargs="+", help="NAME to read, NAME=VALUE to set (VALUE is YAML: 0.2, [1, 2], true)"
    )
    p.add_argument(
        "--timeout", type=positive_float, default=5.0, help="s to wait for the node's parameter services"
    )


def run(args: argparse.Namespace) -> int:
    import rclpy
    import yaml
    from rclpy.parameter import Parameter, parameter_value_to_python
    from rclpy.parameter_client import AsyncParameterClient

    sets, gets = {}, []
    for item in args.items:
        name, sep, text = item.partition("=")
        if not name:
            raise UserError(f"bad item {item!r}: expected NAME or NAME=VALUE")
        if sep:
            try:
                sets[name] = yaml.safe_load(text)
            except yaml.YAMLError as exc:
                raise UserError(f"{name}: value {text!r} is not valid YAML: {exc}") from exc
        else:
            gets.append(name)
    node_name = args.node if args.node.startswith("/") else f"/{args.node}"
    rclpy.init()
    node = rclpy.create_node("gimbal_ws_param")
    try:
        client = AsyncParameterClient(node, node_name)
        if not client.wait_for_services(timeout_sec=args.timeout):
            raise RunFailed(f"node {node_name} not found in ROS domain (is it running, same ROS_DOMAIN_ID?)")

        def wait(future):
            rclpy.spin_until_future_complete(node, future, timeout_sec=args.timeout)
            if not future.done():
                raise RunFailed(f"{node_name} did not answer within {args.timeout} s")
            return future.result()

        failed = 0
        if sets:
            params = [Parameter(k, value=v) for k, v in sets.items()]
            for p, result in zip(params, wait(client.set_parameters(params)).results, strict=True):
                if result.successful:
                    print(f"{p.name} = {p.value!r}: set")
                else:
                    failed += 1
                    print(f"{p.name} = {p.value!r}: refused: {result.reason}")
        if gets:
            values = wait(client.get_parameters(gets)).values
            for name, value in zip(gets, values, strict=True):
                print(f"{name} = {parameter_value_to_python(value)!r}")
        return 1 if failed else 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
