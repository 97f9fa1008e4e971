"""Helpers for tests of a run's process life cycle: which processes a runner started (found by the
``GIMBAL_PARENT_PID`` the runner puts in each child's environment, so they are found even after
they were re-parented), waiting for them to end, and checking a recording is complete."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from gimbal_common.ros.lifeline import PARENT_ENV

REPO = Path(__file__).resolve().parents[1]
GIMBAL_WS = str(Path(sys.executable).parent / "gimbal-ws")


def children_of(runner_pid: int) -> list[int]:
    """Live processes started by the runner ``runner_pid`` (zombies excluded)."""
    needle = f"{PARENT_ENV}={runner_pid}".encode()
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            env = Path(f"/proc/{entry}/environ").read_bytes()
            state = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z" and needle in env.split(b"\0"):
            found.append(int(entry))
    return found


def wait_gone(runner_pid: int, within_s: float) -> list[int]:
    """Wait up to ``within_s`` for every process of the runner to end; the ones still alive."""
    deadline = time.monotonic() + within_s
    while True:
        alive = children_of(runner_pid)
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.05)


def assert_stopped(proc: subprocess.Popen, code: int, within_s: float = 2.0) -> tuple[str, str]:
    """Once the runner ``proc`` was signalled: every process of it ends within ``within_s`` (any
    left are killed, then the test fails naming them) and it exits ``code``; its (stdout, stderr)."""
    t0 = time.monotonic()
    left = wait_gone(proc.pid, within_s)
    stopped_s = time.monotonic() - t0
    kill_all(left)
    out, err = proc.communicate(timeout=20)
    assert not left, f"still running {stopped_s:.1f} s after the signal: {left}"
    assert proc.returncode == code, err
    return out, err


def kill_all(pids: list[int]) -> None:
    for pid in pids:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)


def long_scenario(tmp: Path, duration_s: float = 20.0, name: str = "long_S3") -> Path:
    """The paper's Test 1 S3 lengthened to ``duration_s``, so a run is still going when signalled."""
    text = (REPO / "scenarios" / "test1_S3.yaml").read_text()
    text = text.replace("name: test1_S3", f"name: {name}")
    lines = [f"duration: {duration_s:g} s" if ln.startswith("duration:") else ln for ln in text.splitlines()]
    lines = [ln if not ln.startswith("loop:") else "loop: cascade" for ln in lines]
    path = tmp / f"{name}.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def start_runner(args: list[str], cwd: Path) -> subprocess.Popen:
    """``gimbal-ws ARGS`` in its own session (a test's signal reaches only the runner)."""
    env = dict(os.environ)
    env.pop(PARENT_ENV, None)
    return subprocess.Popen(
        [GIMBAL_WS, *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def wait_stepping(log: Path, timeout_s: float = 60.0, proc: subprocess.Popen | None = None) -> None:
    """Wait until the plant's log (``<out>/logs/<run>/plant.log`` or composed.log) shows progress."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if log.exists() and "GIMBAL_PROGRESS" in log.read_text(errors="replace"):
            return
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"runner exited early ({proc.returncode}): {proc.communicate()}")
        time.sleep(0.1)
    raise AssertionError(f"{log}: no progress within {timeout_s} s")


def assert_finalized(bag: Path) -> dict[str, int]:
    """The bag's MCAP has its summary (mcap's indexed reader uses it) and opens in rosbags; returns
    the message count per topic."""
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    mcap = next(bag.glob("*.mcap"))
    with open(mcap, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None, f"{mcap}: no summary section"
        counts = {
            summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()
        }
        n = sum(1 for _ in reader.iter_messages())
    assert n == summary.statistics.message_count
    with AnyReader([bag]) as reader:
        assert sum(1 for _ in reader.messages()) == n
    return counts
