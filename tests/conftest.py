"""Test isolation shared by every ROS test.

* ``ros_domain`` (session): a ROS domain ID claimed for this test session and xdist worker alone,
  with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` set in ``os.environ`` for the whole session, so two
  test runs on one machine never hear each other.
* ``ros_procs``: starts processes in that domain and kills every one of them (by pid, whole process
  group) at teardown, so nothing is left running even when a test fails.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from gimbal_ws.graph.isolation import CLAIMED_ENV, claim_domain, isolated_env

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent


@pytest.fixture(scope="session")
def ros_domain() -> Iterator[int]:
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
    claim = claim_domain(preferred_start=os.getpid() * 7 + int(worker.lstrip("gw") or 0))
    saved = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", CLAIMED_ENV)}
    os.environ.update(isolated_env(claim.domain_id, base={}))
    try:
        yield claim.domain_id
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        claim.release()


class ProcessSet:
    """Processes started for one test, all in the test session's private domain."""

    def __init__(self, domain_id: int) -> None:
        self.domain_id = domain_id
        self.procs: list[subprocess.Popen] = []

    def start(self, argv: list[str], **kwargs) -> subprocess.Popen:
        env = isolated_env(self.domain_id, base=kwargs.pop("env", None))
        exe = argv[0]
        if not os.path.isabs(exe) and (VENV_BIN / exe).exists():
            argv = [str(VENV_BIN / exe), *argv[1:]]
        proc = subprocess.Popen(
            argv,
            env=env,
            stdout=kwargs.pop("stdout", subprocess.PIPE),
            stderr=kwargs.pop("stderr", subprocess.STDOUT),
            start_new_session=True,
            text=True,
            **kwargs,
        )
        self.procs.append(proc)
        return proc

    def cleanup(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGKILL)
        deadline = time.monotonic() + 10
        for proc in self.procs:
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            if proc.stdout:
                proc.stdout.close()


@pytest.fixture
def ros_procs(ros_domain: int) -> Iterator[ProcessSet]:
    procs = ProcessSet(ros_domain)
    try:
        yield procs
    finally:
        procs.cleanup()


@pytest.fixture
def context(ros_domain):
    """An rclpy context of its own in the session's domain, shut down after the test."""
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


@pytest.fixture
def probe(ros_domain):
    """A node listening to the graph in the session's domain (tests/ros_probe.py), closed after."""
    from ros_probe import Probe

    p = Probe("test_probe")
    yield p
    p.close()
