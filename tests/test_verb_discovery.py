"""What makes the by-hand verbs quick (issue 13): ``up``'s announcement profile, numpy loaded only
when used, and the list verbs' bounded listening, honest about an empty domain."""

from __future__ import annotations

import contextlib
import re
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from gimbal_ws.graph.isolation import claim_domain, isolated_env
from gimbal_ws.live import daemon_link, discovery

BIN = Path(sys.executable).parent


@pytest.fixture
def own_domain() -> Iterator[tuple[int, dict[str, str]]]:
    """A ROS domain of this test's own (nothing runs in it unless the test starts it) and the
    environment of a process in it; any graph daemon left there is stopped at the end."""
    with claim_domain() as claim:
        env = isolated_env(claim.domain_id)
        try:
            yield claim.domain_id, env
        finally:
            if daemon_link.socket_path(env).exists():
                _gimbal_ws(env, "daemon", "stop")


def test_the_profile_announces_at_the_chosen_period_and_a_users_own_profile_wins(tmp_path) -> None:
    env = discovery.environment({"PATH": "/bin"}, tmp_path / "run")
    text = Path(env[discovery.PROFILE_ENV]).read_text()
    assert "<leaseAnnouncement><sec>0</sec><nanosec>300000000</nanosec></leaseAnnouncement>" in text
    assert "<nanosec>1500000000</nanosec>" not in discovery.profile_xml(1.5)
    assert "<sec>1</sec><nanosec>500000000</nanosec>" in discovery.profile_xml(1.5)
    own = {discovery.PROFILE_ENV: "/etc/my_profile.xml"}
    assert discovery.environment(own, tmp_path / "other") == own
    assert not (tmp_path / "other").exists()


@pytest.mark.ros
def test_fast_dds_takes_the_profile_without_complaint(tmp_path, own_domain) -> None:
    env = discovery.environment(own_domain[1], tmp_path)
    code = (
        "import rclpy; rclpy.init(); n = rclpy.create_node('profile_check'); "
        "n.destroy_node(); rclpy.shutdown(); print('ok')"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"
    assert "error" not in out.stderr.lower(), out.stderr  # Fast DDS reports a bad profile on stderr


def test_numpy_stays_unloaded_until_used_and_then_works() -> None:
    code = """
import sys
from gimbal_ws.live import rosimport
rosimport.install()
rosimport.lazy_numpy()
import geometry_msgs.msg, rcl_interfaces.srv
from rcl_interfaces.srv import GetParameters
GetParameters.__class__.__import_type_support__()  # pulls in service_msgs, which imports numpy
loaded_before = type(sys.modules["numpy"]).__name__
from geometry_msgs.msg import PoseWithCovariance
cov = PoseWithCovariance().covariance  # a numpy array: numpy is imported now, in full
import numpy
print(loaded_before, type(cov).__name__, numpy.linalg.norm([3.0, 4.0]), type(sys.modules["numpy"]).__name__)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["_NumpyOnFirstUse", "ndarray", "5.0", "module"]


@pytest.mark.ros
@pytest.mark.parametrize("verb", [("topic", "list"), ("node", "list")])
def test_list_verbs_in_an_empty_domain_stop_soon_and_say_nothing_was_found(verb, own_domain) -> None:
    domain_id, env = own_domain
    out = _gimbal_ws(env, *verb)
    assert out.returncode == 0, out.stderr
    assert out.stdout == ""
    match = re.search(r"no (topics|nodes) found in ROS domain (\d+) within ([\d.]+) s", out.stderr)
    assert match, out.stderr
    assert int(match[2]) == domain_id
    # It listened about DISCOVERY_EMPTY_S, not the 5 s it used to wait (its own clock: the process's
    # start-up on a loaded machine is not part of the bound).
    assert discovery.DISCOVERY_EMPTY_S <= float(match[3]) < discovery.DISCOVERY_MAX_S + 1.0


def _as_from_a_shell(env: dict[str, str]) -> dict[str, str]:
    """``env`` as a user's shell has it: the venv's ros_wheels_bootstrapper has not run yet."""
    from gimbal_ws.live import ros_libraries

    return {k: v for k, v in env.items() if k not in (ros_libraries.GUARD, "LD_LIBRARY_PATH")}


def _gimbal_ws(env: dict[str, str], *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(BIN / "gimbal-ws"), *args], env=env, capture_output=True, text=True, timeout=120
    )


@pytest.mark.ros
@pytest.mark.parametrize(
    "args", [("topic", "echo", "/nobody/publishes", "--once"), ("param", "get", "no_such_node", "x")]
)
def test_a_verb_that_finds_nothing_names_the_domain_it_looked_in(args, own_domain) -> None:
    domain_id, env = own_domain
    out = _gimbal_ws(env, *args, "--timeout", "0.5")
    assert out.returncode == 1, out.stderr
    assert f"in ROS domain {domain_id} within 0.5 s" in out.stderr
    assert "Traceback" not in out.stderr and len(out.stderr.splitlines()) == 1, out.stderr


@pytest.mark.ros
def test_a_daemon_started_by_hand_answers_then_ends_after_its_idle_bound(own_domain) -> None:
    domain_id, env = own_domain
    path = daemon_link.socket_path(env)
    assert _gimbal_ws(env, "daemon", "status").returncode == 1
    started = _gimbal_ws(env, "daemon", "start", "--idle", "3")
    assert started.returncode == 0, started.stderr
    status = _gimbal_ws(env, "daemon", "status")
    assert status.returncode == 0 and "idle bound 3 s" in status.stdout, status.stdout + status.stderr
    answered = int(re.search(r"(\d+) requests answered", status.stdout)[1])
    # an empty domain, answered by the daemon: from a shell, without the ROS libraries' re-exec
    listed = _gimbal_ws(_as_from_a_shell(env), "topic", "list")
    assert listed.returncode == 0 and listed.stdout == "", listed.stderr
    assert f"no topics found in ROS domain {domain_id}" in listed.stderr
    later = _gimbal_ws(env, "daemon", "status")
    assert int(re.search(r"(\d+) requests answered", later.stdout)[1]) >= answered + 2  # list + status
    # It ends by itself once idle for 3 s (bounded: a loaded machine may be slow to notice).
    deadline = time.monotonic() + 60
    while path.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not path.exists()
    assert _gimbal_ws(env, "daemon", "status").returncode == 1


@pytest.mark.ros
def test_a_stale_daemon_socket_means_no_daemon_and_the_verbs_discover_themselves(own_domain) -> None:
    import socket

    domain_id, env = own_domain
    path = daemon_link.socket_path(env)
    path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as dead:  # a daemon that died
        dead.bind(str(path))
    try:
        # From a shell: the socket is there, so the ROS libraries' re-exec is deferred
        # (gimbal_ws.live.ros_libraries), then done when no daemon answers.
        out = _gimbal_ws(_as_from_a_shell(env), "node", "list")
    finally:
        path.unlink()
    assert out.returncode == 0, out.stderr
    assert f"no nodes found in ROS domain {domain_id}" in out.stderr


def test_the_daemon_socket_is_per_domain_and_discovery_setting() -> None:
    base = {"ROS_DOMAIN_ID": "7", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    path = daemon_link.socket_path(base)
    assert path.name.startswith("graph-7-")
    assert daemon_link.socket_path({**base, "ROS_DOMAIN_ID": "8"}) != path
    assert daemon_link.socket_path({**base, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}) != path
    # up's quick-announcement profile does not change which graph is heard
    assert daemon_link.socket_path({**base, discovery.PROFILE_ENV: "/x.xml"}) == path


def test_the_parameter_type_labels_are_rcl_interfaces_types() -> None:
    from rcl_interfaces.msg import ParameterType

    from gimbal_ws.live.params import TYPE_LABELS

    names = {
        "BOOL": "Boolean value is",
        "INTEGER": "Integer value is",
        "DOUBLE": "Double value is",
        "STRING": "String value is",
        "BYTE_ARRAY": "Byte values are",
        "BOOL_ARRAY": "Boolean values are",
        "INTEGER_ARRAY": "Integer values are",
        "DOUBLE_ARRAY": "Double values are",
        "STRING_ARRAY": "String values are",
    }
    assert {getattr(ParameterType, f"PARAMETER_{n}"): label for n, label in names.items()} == TYPE_LABELS


def test_only_a_verb_that_asks_a_daemon_defers_the_ros_libraries() -> None:
    from gimbal_ws.live.ros_libraries import GUARD, should_defer

    def defer(*words: str, env: dict[str, str] | None = None, socket: bool = True) -> bool:
        return should_defer(["/venv/bin/python", "/venv/bin/gimbal-ws", *words], env or {}, lambda: socket)

    assert defer("topic", "list") and defer("node", "list") and defer("param", "get", "controller", "x")
    assert defer("topic", "echo", "/gimbal/los_rate", "--once")
    assert not defer("topic", "list", socket=False)  # no daemon: the bootstrapper re-executes at once
    assert not defer("topic", "list", "--no-daemon")
    assert not defer("topic", "list", env={"GIMBAL_WS_NO_DAEMON": "1"})
    assert not defer("topic", "list", env={GUARD: "1"})  # already re-executed
    assert not defer("up") and not defer("record") and not defer("daemon", "start") and not defer("run", "x")
    assert not defer("run", "x", "--engine", "graph") and not defer("run", "x", "--out", "core")
    assert not defer()
    # nor loads one a help or an in-process engine run (whether or not a daemon answers)
    assert defer("topic", "--help", socket=False) and defer("--help", socket=False) and defer("run", "-h")
    assert defer("run", "x.yaml", "--engine", "core", socket=False) and defer("run", "--engine=core", "x")
    assert not defer("run", "x", "--engine", "core", env={GUARD: "1"})
    assert defer("paper", "--engine", "core", socket=False) and not defer("paper", "--engine", "graph")
    assert (
        not defer("paper")
        and defer("validate", "x.yaml", socket=False)
        and not defer("validate", "x.yaml", env={GUARD: "1"})
    )
    assert all(defer(v, "x.mcap", socket=False) for v in ("inspect", "export", "plot", "allan"))
    assert defer("analyze", socket=False) and not defer("study", "x.yaml") and not defer("budget", "x.yaml")
    assert not should_defer(["/venv/bin/python", "-c", "pass", "topic"], {}, lambda: True)


PARENT = """
import os, subprocess, sys
from gimbal_common.ros.lifeline import child_env
argv = [sys.executable, "-m", "gimbal_ws.live.graph_daemon"]
daemon = subprocess.Popen(argv, env=child_env(dict(os.environ)))
print(daemon.pid, flush=True)
daemon.wait()
"""


@pytest.mark.ros
def test_up_s_daemon_ends_when_its_owner_dies_however(own_domain) -> None:
    import os
    import signal

    env = own_domain[1]
    try:
        # an owner as `up` is: the daemon is its child, tied to it by GIMBAL_PARENT_PID
        owner = subprocess.Popen([sys.executable, "-c", PARENT], env=env, stdout=subprocess.PIPE, text=True)
        daemon_pid = int(owner.stdout.readline())
        deadline = time.monotonic() + 90  # rclpy's import and a participant under load
        while _gimbal_ws(env, "daemon", "status").returncode != 0:
            assert time.monotonic() < deadline and owner.poll() is None, "the daemon never answered"
        owner.kill()  # SIGKILL: the owner cannot stop it
        owner.wait()
        deadline = time.monotonic() + 30
        while _alive(daemon_pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(daemon_pid), "the daemon outlived its owner"
        assert not daemon_link.socket_path(env).exists()
    finally:
        with contextlib.suppress(ProcessLookupError, NameError):
            os.kill(daemon_pid, signal.SIGKILL)


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie, reaped by nobody until init does, counts as ended)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False
