"""`--foxglove [HOST:]PORT`: loopback unless another address is asked for, and then a warning that
the bridge serves without authentication."""

from __future__ import annotations

import argparse
import signal
import sys

import pytest

from gimbal_ws.cli import build_parser
from gimbal_ws.commands.argtypes import host_port


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("8765", ("127.0.0.1", 8765)),
        ("0", ("127.0.0.1", 0)),
        ("0.0.0.0:9000", ("0.0.0.0", 9000)),
        ("gimbal-pc.local:8765", ("gimbal-pc.local", 8765)),
        ("[::]:8765", ("::", 8765)),
    ],
)
def test_host_port(text, expected):
    assert host_port(text) == expected


@pytest.mark.parametrize("text", ["http", "70000", "-1", ":8765", "0.0.0.0:", "0.0.0.0"])
def test_bad_host_port_says_what_is_expected(text):
    with pytest.raises(argparse.ArgumentTypeError, match=r"expected \[HOST:\]PORT"):
        host_port(text)


def test_up_defaults_to_loopback_and_takes_a_host():
    parse = build_parser("up").parse_args
    assert parse(["up", "--foxglove"]).foxglove == ("127.0.0.1", 8765)
    assert parse(["up", "--foxglove", "9001"]).foxglove == ("127.0.0.1", 9001)
    assert parse(["up", "--foxglove", "0.0.0.0:9001"]).foxglove == ("0.0.0.0", 9001)
    assert parse(["up"]).foxglove is None


def _bridge_lines(ros_procs, host: str) -> list[str]:
    proc = ros_procs.start(
        [sys.executable, "-m", "gimbal_ws.live.foxglove_bridge", "--host", host, "--port", "0"]
    )
    lines = []
    for line in proc.stdout:  # bounded: the process is killed at teardown if it hangs
        lines.append(line.rstrip("\n"))
        if "serving on" in line:
            break
    proc.send_signal(signal.SIGINT)
    lines += [line.rstrip("\n") for line in proc.stdout]  # to its end (the pipe closes as it exits)
    proc.wait(timeout=60)
    return lines


@pytest.mark.ros
def test_the_bridge_warns_when_it_listens_beyond_loopback(ros_procs):
    every = _bridge_lines(ros_procs, "0.0.0.0")
    assert any(line.startswith("foxglove bridge: serving on ws://0.0.0.0:") for line in every), every
    warning = [line for line in every if "warning" in line]
    assert len(warning) == 1 and "every interface of this machine, without authentication" in warning[0], (
        every
    )
    local = _bridge_lines(ros_procs, "127.0.0.1")
    assert any(line.startswith("foxglove bridge: serving on ws://127.0.0.1:") for line in local), local
    assert not any("warning" in line for line in local)


def test_the_bridges_listener_takes_every_event_the_sdk_reports() -> None:
    """A subscription to a latched topic asks for it again; an unsubscribe, or any other event,
    is taken without an error (the SDK calls each of its listener's hooks)."""
    import threading
    import types

    from foxglove.websocket import ServerListener

    from gimbal_ws.live.foxglove_bridge import listener

    bridge = types.SimpleNamespace(resend=threading.Event())
    got = listener(bridge)
    hooks = [name for name in dir(ServerListener) if name.startswith("on_")]
    assert "on_unsubscribe" in hooks and all(callable(getattr(got, name)) for name in hooks)
    got.on_subscribe(None, types.SimpleNamespace(topic="/tf"))
    assert not bridge.resend.is_set()
    got.on_unsubscribe(None, types.SimpleNamespace(topic="/tf_static"))
    got.on_subscribe(None, types.SimpleNamespace(topic="/tf_static"))
    assert bridge.resend.is_set()
