"""A Foxglove WebSocket server (foxglove-sdk) that serves every topic of the ROS graph live.

Each topic is subscribed raw (the CDR bytes the nodes sent, no decoding) and served on a channel
with message encoding ``cdr`` and its ``ros2msg`` schema (the full definition, as in the bags), so
Foxglove decodes it as it decodes a recording. /tf, /tf_static and /robot_description are derived
from /gimbal/joint_states as in the recordings (``gimbal_ws.recording.tf``); the latched ones are
sent again to every client that subscribes. Log times are the messages' header stamps.

Run: ``python -m gimbal_ws.live.foxglove_bridge [--port 8765] [--host 127.0.0.1]`` (``gimbal-ws up
--foxglove [HOST:]PORT`` starts it); SIGINT/SIGTERM stop it. Open ``foxglove/gimbal.json`` as the
layout. It listens on the loopback address unless given another; it has no authentication, so a
host that other machines reach (0.0.0.0: every interface) is said with a warning.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from typing import Any

from gimbal_common.ros.ports import DERIVED
from gimbal_common.ros.topics import JOINT_STATES

POLL_PERIOD_S = 0.5
EXCLUDE = ("/rosout", "/parameter_events", "/gimbal/lockstep/ready")


class Bridge:
    """Topics of ``node``'s graph to foxglove channels; call ``poll()`` now and then."""

    def __init__(self, node: Any, derive_tf: bool = True) -> None:
        from gimbal_ws.recording.tf import TfDeriver, urdf_from_metadata

        self.node = node
        self.channels: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self.latched: dict[str, tuple[bytes, int]] = {}
        self.resend = threading.Event()
        self._derived = {name: topic.type for name, topic in DERIVED.items()} if derive_tf else {}
        self._tf = TfDeriver(urdf_from_metadata(None)) if derive_tf else None
        self._stamped: dict[str, bool] = {}

    def channel(self, topic: str, type_name: str) -> Any:
        import foxglove
        from gimbal_ws.recording import msgdefs

        if topic not in self.channels:
            full = msgdefs.normalize_type(type_name)
            schema = foxglove.Schema(
                name=full, encoding="ros2msg", data=msgdefs.full_definition(full).encode()
            )
            self.channels[topic] = foxglove.Channel(topic, schema=schema, message_encoding="cdr")
            self.counts[topic] = 0
        return self.channels[topic]

    def poll(self) -> None:
        from gimbal_ws.live.probe import matching_qos, message_class
        from gimbal_ws.recording import msgdefs

        for topic, types in self.node.get_topic_names_and_types():
            if topic in self.channels or topic in EXCLUDE or topic in self._derived or not types:
                continue
            if not self.node.get_publishers_info_by_topic(topic):
                continue
            try:
                self._stamped[topic] = msgdefs.first_field_is_stamp(types[0])
                self.channel(topic, types[0])
                cls = message_class(types[0])
            except Exception as exc:  # noqa: BLE001 - one odd topic must not stop the bridge
                self.node.get_logger().error(f"not serving {topic}: {exc}")
                self._derived[topic] = types[0]  # never retried
                continue
            self.node.create_subscription(
                cls,
                topic,
                lambda raw, topic=topic: self.on_message(topic, raw),
                matching_qos(self.node, topic),
                raw=True,
            )
        if self.resend.is_set():
            self.resend.clear()
            for topic, (data, t_ns) in self.latched.items():
                self.channels[topic].log(data, log_time=t_ns)

    def on_message(self, topic: str, raw: bytes) -> None:
        from gimbal_common.ros.wire import stamp_ns

        t_ns = stamp_ns(raw) if self._stamped.get(topic) else time.time_ns()
        self.channels[topic].log(bytes(raw), log_time=t_ns)
        self.counts[topic] += 1
        if self._tf is not None and topic == JOINT_STATES:
            for derived, data, stamp in self._tf.on_joint_states(raw):
                self.channel(derived, self._derived[derived]).log(data, log_time=stamp)
                self.counts[derived] += 1
                if DERIVED[derived].latched:
                    self.latched[derived] = (data, stamp)


def listener(bridge: Bridge) -> Any:
    """The server's listener: the latched topics sent again when a client subscribes to one; every
    other event the SDK reports (an unsubscribe, a client's own channel, ...) as its base class
    takes it (the SDK calls each of them: a listener without one logged an AttributeError)."""
    from foxglove.websocket import ServerListener

    class Listener(ServerListener):
        def on_subscribe(self, client: Any, channel: Any) -> None:
            if channel.topic in DERIVED and DERIVED[channel.topic].latched:
                bridge.resend.set()

    return Listener()


def _loopback(host: str) -> bool:
    import ipaddress

    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def _url_host(host: str) -> str:
    return f"[{host}]" if ":" in host else host


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="Serve every topic of the ROS graph to Foxglove (WebSocket)."
    )
    parser.add_argument("--port", type=int, default=8765, help="TCP port (default 8765; 0 = any free port)")
    parser.add_argument(
        "--host", default="127.0.0.1", help="address to bind (default 127.0.0.1; 0.0.0.0: every interface)"
    )
    args = parser.parse_args(argv)

    import foxglove
    from gimbal_ws.live.probe import probe_node

    stop = False

    def on_signal(_signum: int, _frame: object) -> None:
        nonlocal stop
        stop = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    foxglove.set_log_level("WARN")
    with probe_node("gimbal_foxglove_bridge") as node:
        from rclpy.executors import SingleThreadedExecutor

        bridge = Bridge(node)
        try:
            server = foxglove.start_server(
                name="gimbal_sim", host=args.host, port=args.port, server_listener=listener(bridge)
            )
        except Exception as exc:  # noqa: BLE001 - e.g. the port is taken: one line, exit 2
            where = f"{_url_host(args.host)}:{args.port}"
            print(f"foxglove bridge: cannot serve on {where}: {exc}", file=sys.stderr)
            return 2
        print(f"foxglove bridge: serving on ws://{_url_host(args.host)}:{server.port}", flush=True)
        if not _loopback(args.host):
            every = "every interface of this machine" if args.host in ("0.0.0.0", "::") else args.host
            print(
                f"foxglove bridge: warning: listening on {every}, without authentication: anyone who "
                f"reaches port {server.port} can read every topic",
                flush=True,
            )
        executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        next_poll = 0.0
        try:
            while not stop:
                if time.monotonic() >= next_poll:
                    bridge.poll()
                    next_poll = time.monotonic() + POLL_PERIOD_S
                executor.spin_once(timeout_sec=0.05)
        finally:
            server.stop()
            executor.shutdown(timeout_sec=1.0)
    print(f"foxglove bridge: stopped; served {sum(bridge.counts.values())} messages", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
