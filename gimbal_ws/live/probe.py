"""A short-lived rclpy node in the user's ROS domain for the by-hand verbs: discovery that settles,
message types by name, raw subscriptions with a QoS that matches the publishers, CDR decoded from the
message definitions (``gimbal_ws.recording.msgdefs``) and printed as the ros2 CLI prints it."""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from gimbal_ws.errors import RunFailed, UserError
from gimbal_ws.live import rosimport

# What the ros2 CLI hides too: its own parameter/log plumbing is shown only with --include-hidden.
HIDDEN_TOPICS = ("/parameter_events", "/rosout")
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"
DISCOVERY_MAX_S = 5.0  # longest wait for the graph to settle (a loaded machine is slow)
DISCOVERY_QUIET_S = 0.5  # the graph has settled when nothing new appeared for this long


@contextmanager
def probe_node(name: str = "gimbal_ws_cli") -> Iterator[Any]:
    """An rclpy node in its own context (no rosout, no parameter services), shut down on exit."""
    rosimport.install()
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(
        name,
        context=context,
        enable_rosout=False,
        start_parameter_services=False,
        # The type description service imports service_msgs (and numpy) for nothing a probe needs.
        parameter_overrides=[Parameter("start_type_description_service", value=False)],
    )
    try:
        yield node
    finally:
        node.destroy_node()
        context.try_shutdown()


def graph_snapshot(node: Any) -> tuple[list[tuple[str, str]], dict[str, list[str]], bool]:
    """(nodes, topics with their types, complete). Endpoints come with each participant's endpoint
    discovery, node names with its graph announcement (``ros_discovery_info``), which can arrive
    seconds later on a loaded machine: ``complete`` once every node has its publishers and every
    publisher's node is named (until then rmw reports it as ``_NODE_NAME_UNKNOWN_``)."""
    names = sorted((n, ns) for n, ns in node.get_node_names_and_namespaces() if n != node.get_name())
    complete = bool(names)
    for name, namespace in names:
        try:
            if not node.get_publisher_names_and_types_by_node(name, namespace):
                complete = False
        except Exception:  # noqa: BLE001 - a node that left meanwhile
            complete = False
    topics = {t: list(types) for t, types in node.get_topic_names_and_types()}
    if complete:
        for topic in topics:
            if any(p.node_name == UNKNOWN_NODE for p in node.get_publishers_info_by_topic(topic)):
                complete = False
                break
    return names, topics, complete


def settled_graph(node: Any, spin_time: float = 0.0) -> tuple[list[tuple[str, str]], dict[str, list[str]]]:
    """The graph once discovery has settled: complete and unchanged for DISCOVERY_QUIET_S (at most
    DISCOVERY_MAX_S). ``spin_time`` (the ros2 CLI's ``--spin-time``) is a least time to listen: a
    participant that answers late on a loaded machine is missed by the quiet rule alone."""
    start = time.monotonic()
    spin_until = start + max(spin_time, 0.0)
    deadline = max(start + DISCOVERY_MAX_S, spin_until + DISCOVERY_QUIET_S)
    last, since = graph_snapshot(node), start
    while time.monotonic() < deadline:
        time.sleep(0.03)
        value = graph_snapshot(node)
        now = time.monotonic()
        if value != last:
            last, since = value, now
        # Quiet for DISCOVERY_QUIET_S, or for half the time discovery has taken so far: a loaded
        # machine discovers slowly, and a short pause between two participants is not the end.
        elif last[2] and now >= spin_until and now - since >= max(DISCOVERY_QUIET_S, (since - start) / 2):
            break
    return last[0], last[1]


def topic_types(node: Any, include_hidden: bool = False, spin_time: float = 0.0) -> dict[str, list[str]]:
    topics = settled_graph(node, spin_time)[1]
    return {t: v for t, v in topics.items() if include_hidden or t not in HIDDEN_TOPICS}


def add_spin_time(parser: Any) -> None:
    """The ros2 CLI's ``--spin-time`` for the verbs that list what discovery found."""
    parser.add_argument(
        "--spin-time",
        type=float,
        default=0.0,
        metavar="S",
        help="listen at least S seconds for discovery (default: until the graph is quiet, at most "
        f"{DISCOVERY_MAX_S:g} s); raise it on a loaded machine or a large graph",
    )


def wait_topic_type(node: Any, topic: str, timeout: float) -> str:
    """The type of ``topic`` once a publisher of it is seen (RunFailed after ``timeout``)."""
    deadline = time.monotonic() + timeout
    while True:
        types = dict(node.get_topic_names_and_types()).get(topic)
        if types and node.get_publishers_info_by_topic(topic):
            return types[0]
        if time.monotonic() > deadline:
            raise RunFailed(
                f"no publisher of {topic} in ROS domain (is the graph running, same ROS_DOMAIN_ID?)"
            )
        time.sleep(0.03)


def message_class(type_name: str) -> type:
    """The Python message class of ``pkg/msg/Type`` (its type support is what rclpy subscribes with)."""
    from gimbal_ws.recording import msgdefs

    pkg, ns, name = msgdefs.normalize_type(type_name).split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{ns}"), name)
    except (ImportError, AttributeError) as exc:
        raise UserError(f"message type {type_name} is not installed in this environment") from exc


def matching_qos(node: Any, topic: str) -> Any:
    """A reader QoS that matches every publisher of ``topic`` and gets what they keep: reliable
    unless one offers only best effort, transient local when all publishers are (a late joiner then
    receives e.g. /robot_description), history deep enough for bursts."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    pubs = node.get_publishers_info_by_topic(topic)
    best_effort = any(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for p in pubs)
    latched = bool(pubs) and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1000,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def decoder(type_name: str) -> Callable[[bytes], Any]:
    """CDR bytes -> a message object built from the ``ros2msg`` definition (no Python class)."""
    from mcap_ros2._dynamic import generate_dynamic

    from gimbal_ws.recording import msgdefs

    full = msgdefs.normalize_type(type_name)
    return generate_dynamic(full, msgdefs.full_definition(full))[full]


def to_plain(value: Any) -> Any:
    """A decoded message as dicts, lists and scalars in field order (what ros2 topic echo prints)."""
    slots = getattr(value, "__slots__", None)
    if slots is not None and not isinstance(value, (str, bytes)):
        return {name: to_plain(getattr(value, name)) for name in slots}
    if isinstance(value, (list, tuple)):
        return [to_plain(v) for v in value]
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if hasattr(value, "tolist"):
        return value.tolist()
    return value


def field(value: Any, path: str) -> Any:
    """``a.b.c`` of a plain message (``--field``); list items by index (``position.0``)."""
    for part in path.split("."):
        if isinstance(value, dict) and part in value:
            value = value[part]
        elif isinstance(value, list) and part.lstrip("-").isdigit() and -len(value) <= int(part) < len(value):
            value = value[int(part)]
        else:
            raise UserError(f"--field {path}: no field {part!r} (has: {_names(value)})")
    return value


def _names(value: Any) -> str:
    if isinstance(value, dict):
        return ", ".join(value)
    if isinstance(value, list):
        return f"indices 0..{len(value) - 1}"
    return "nothing: a scalar"


def to_yaml(value: Any) -> str:
    """YAML as ``ros2 topic echo`` prints it (block style, fields in order)."""
    import yaml

    if not isinstance(value, (dict, list)):
        return yaml.safe_dump(value, default_flow_style=False).removesuffix("...\n")
    return yaml.safe_dump(value, sort_keys=False, default_flow_style=False, width=1000)
