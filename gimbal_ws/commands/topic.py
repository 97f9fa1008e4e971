"""gimbal-ws topic: list, echo and measure the rate of topics of a running graph (``ros2 topic``).

``list`` prints every topic (``-t``: with its type), ``echo TOPIC`` prints each message as YAML
followed by ``---`` (``--once``: the first one only; ``--field F``: one field, e.g. ``vector.y``),
``hz TOPIC`` prints the receive rate every second as ``ros2 topic hz`` does. Messages are taken as
CDR bytes and decoded from their ``ros2msg`` definitions, as the recorder does. Asked of the domain's
graph daemon when one serves (``gimbal-ws up`` runs one: it lists, and subscribes and forwards the
bytes), else done in this process (``--no-daemon`` always does).
"""

from __future__ import annotations

import argparse
import math
import sys
import time

from gimbal_ws.commands import options as opt
from gimbal_ws.common.errors import RunFailed

STOPS_ON_CTRL_C = True  # echo and hz run until Ctrl-C: it ends them with exit 0
HELP = "list, echo or measure the rate of topics of a running graph (the ros2 topic of this venv)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from gimbal_ws.live.probe import add_no_daemon, add_spin_time

    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    ls = sub.add_parser("list", help="the topics in the ROS domain", description="the topics in the domain")
    ls.add_argument("-t", "--show-types", action="store_true", help="print each topic's type too")
    ls.add_argument("--include-hidden", action="store_true", help="also /rosout and /parameter_events")
    add_spin_time(ls)
    add_no_daemon(ls)
    echo = sub.add_parser(
        "echo", help="print a topic's messages as YAML", description="print messages as YAML"
    )
    echo.add_argument("topic", help="topic name, e.g. /gimbal/los_rate")
    echo.add_argument("--once", action="store_true", help="print the first message and exit")
    echo.add_argument("--field", help="print only this field (dotted path, e.g. vector.y or position.0)")
    opt.add_timeout(echo, "to wait for a publisher")
    add_no_daemon(echo)
    hz = sub.add_parser(
        "hz", help="print a topic's receive rate (until Ctrl-C)",
        description="print the receive rate every second, until Ctrl-C",
    )  # fmt: skip
    hz.add_argument("topic", help="topic name, e.g. /gimbal/joint_states")
    hz.add_argument(
        "--window", type=int, default=10000, help="intervals the statistics cover (default 10000)"
    )
    opt.add_timeout(hz, "to wait for a publisher")
    add_no_daemon(hz)


def run(args: argparse.Namespace) -> int:
    import signal

    from gimbal_ws.live.probe import leave, probe_node, use_daemon

    # Ctrl-C and SIGTERM end a verb quietly (exit 0), even when started in a shell's background,
    # where SIGINT is ignored by default.
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.default_int_handler)
    try:
        if args.action == "list":
            return leave(_list(args))
        if use_daemon(args):
            from gimbal_ws.live import daemon_link

            try:
                link = daemon_link.connect()
            except daemon_link.NoDaemon:
                pass
            else:
                with link:
                    return leave({"echo": _echo_daemon, "hz": _hz_daemon}[args.action](link, args))
        with probe_node() as node:
            code = {"echo": _echo, "hz": _hz}[args.action](node, args)
    except KeyboardInterrupt:
        code = 0
    return leave(code)


def _list(args) -> int:
    from gimbal_ws.live.probe import settled

    graph = settled(args)
    for topic, types in sorted(graph.visible_topics(args.include_hidden).items()):
        print(f"{topic} [{', '.join(types)}]" if args.show_types else topic)
    note = graph.note("topics")
    if note:
        print(f"gimbal-ws topic list: {note}", file=sys.stderr)
    return 0


def _daemon_stream(link, args, form: str, **fields):
    """Ask the daemon to subscribe to ``args.topic``; its frames (None each second without a
    message), each message as ``form`` (``daemon_link.FORMS``)."""
    link.request("subscribe", args.timeout, topic=args.topic, timeout=args.timeout, form=form, **fields)
    return link.frames(wait_s=1.0)


def _echo_daemon(link, args) -> int:
    """The daemon decodes and formats (its decoders and YAML are loaded once, not per call)."""
    for frame in _daemon_stream(link, args, "echo", field=args.field):
        if frame is not None and (not _write(frame[1].decode()) or args.once):
            break
    return 0


def _hz_daemon(link, args) -> int:
    frames = _daemon_stream(link, args, "arrival")
    arrivals: list[float] = []
    report = _reporter(arrivals)
    for frame in frames:
        if frame is not None:
            arrivals.append(frame[0])  # the daemon's clock: when the message arrived there
            if len(arrivals) > args.window + 1:
                del arrivals[0]
        if report():
            break
    return 0


def _subscribe(node, topic: str, timeout: float, callback):
    from gimbal_ws.live.probe import matching_qos, message_class, wait_topic_type

    type_name = wait_topic_type(node, topic, timeout)
    node.create_subscription(message_class(type_name), topic, callback, matching_qos(node, topic), raw=True)
    return type_name


def _spin(node, until) -> None:
    """Spin until ``until()`` or SIGINT/SIGTERM (handled here: a process started in the background
    of a shell ignores SIGINT's default, and a KeyboardInterrupt inside a callback is lost)."""
    import signal

    stopped = False

    def on_signal(_signum: int, _frame: object) -> None:
        nonlocal stopped
        stopped = True

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    # EventsExecutor driven by spin_once: the cheapest delivery per message in this rclpy (bench/),
    # so hz measures the topic, not the executor.
    from rclpy.experimental import EventsExecutor

    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    try:
        while not stopped and not until():
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.shutdown(timeout_sec=1.0)
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def _echo(node, args) -> int:
    from gimbal_ws.live.probe import decoder, echo_text, wait_topic_type

    decode = decoder(wait_topic_type(node, args.topic, args.timeout))

    def show(raw: bytes) -> bool:
        return _write(echo_text(decode, raw, args.field))

    printed = 0
    closed = False

    def on_message(raw: bytes) -> None:
        nonlocal printed, closed
        if (args.once and printed) or closed:
            return
        closed = not show(raw)
        printed += 1

    _subscribe(node, args.topic, args.timeout, on_message)
    _spin(node, lambda: (args.once and printed > 0) or closed)
    return 0


def _write(text: str) -> bool:
    """Print ``text``; False once the reader has gone (``echo ... | head``): the verb then ends
    quietly, exit 0, as a shell tool does, instead of a broken-pipe traceback."""
    import os

    try:
        sys.stdout.write(text)
        sys.stdout.flush()
        return True
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)  # the interpreter's last flush must not fail too
        os.dup2(devnull, sys.stdout.fileno())
        return False


def _reporter(arrivals: list[float]):
    """A function to call often: prints the rate of ``arrivals`` once a second; True (stop) once
    the reader of stdout has gone."""
    next_report = time.monotonic() + 1.0

    def report() -> bool:
        nonlocal next_report
        now = time.monotonic()
        if now < next_report:
            return False
        next_report = now + 1.0
        return not _write(("no new messages" if len(arrivals) < 2 else rate_report(arrivals)) + "\n")

    return report


def _hz(node, args) -> int:
    arrivals: list[float] = []

    def on_message(_raw: bytes) -> None:
        arrivals.append(time.monotonic())
        if len(arrivals) > args.window + 1:
            del arrivals[0]

    _subscribe(node, args.topic, args.timeout, on_message)
    _spin(node, _reporter(arrivals))
    return 0


def rate_report(arrivals: list[float]) -> str:
    """``ros2 topic hz``'s report of arrival times (s): rate, min/max/std of the intervals, window."""
    gaps = [b - a for a, b in zip(arrivals, arrivals[1:], strict=False)]
    mean = sum(gaps) / len(gaps)
    std = math.sqrt(sum((g - mean) ** 2 for g in gaps) / len(gaps))
    if mean <= 0:
        raise RunFailed("messages arrived with zero spacing")
    return (
        f"average rate: {1.0 / mean:.3f}\n"
        f"\tmin: {min(gaps):.3f}s max: {max(gaps):.3f}s std dev: {std:.5f}s window: {len(gaps) + 1}"
    )
