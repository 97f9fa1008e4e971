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
from dataclasses import dataclass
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


HARD_LIMIT_S = 60.0  # however loaded the machine, a stop path this long is a hang


def _run_delay_ns(pid: int) -> int | None:
    """How long the process's main thread has been runnable but waiting for a CPU
    (/proc/PID/schedstat, second field), ns; None once it is gone."""
    try:
        return int(Path(f"/proc/{pid}/schedstat").read_text().split()[1])
    except (OSError, IndexError, ValueError):
        return None


def _signal_pending(pid: int, signum: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    pending = 0
    for line in status.splitlines():
        if line.startswith(("SigPnd:", "ShdPnd:")):
            pending |= int(line.split()[1], 16)
    return bool(pending >> (signum - 1) & 1)


@dataclass
class StopTiming:
    """How long a run's stop path took: ``wall_s`` from the moment the signal was taken (the
    runner's pending bit cleared; for a killed runner, its death) until its last node ended, and
    ``queued_s``, the part of it the stop path's processes were ready to run but waited for a CPU:
    the runner's main thread plus the longest wait of a node's main thread (they stop in parallel).
    ``own_s`` = wall - queued is what the stop path itself took: on a loaded 2-core machine the
    queue can hold a ready process for seconds, which no stop path can shorten."""

    wall_s: float
    queued_s: float
    delivery_s: float
    left: list[int]

    @property
    def own_s(self) -> float:
        return self.wall_s - self.queued_s

    def __str__(self) -> str:
        return (
            f"stop path {self.wall_s:.2f} s after the signal was taken ({self.delivery_s:.2f} s after it"
            f" was sent), {self.queued_s:.2f} s of it waiting for a CPU: {self.own_s:.2f} s its own"
        )


def time_stop(runner_pid: int, within_s: float, signum: int | None = None) -> StopTiming:
    """Wait until every process of the runner has ended, for ``within_s`` of the stop path's own
    time (StopTiming.own_s; at most HARD_LIMIT_S of wall time); ``signum``: the signal just sent to
    the runner (measured from when it takes it), None: the runner is already dead."""
    sent = time.monotonic()
    while signum is not None and _signal_pending(runner_pid, signum) and time.monotonic() - sent < 10:
        time.sleep(0.001)
    t0 = time.monotonic()
    first: dict[int, int] = {}
    last: dict[int, int] = {}
    pids = [runner_pid] if signum is not None else []
    while True:
        alive = children_of(runner_pid)
        for pid in pids + alive:
            delay = _run_delay_ns(pid)
            if delay is not None:
                first.setdefault(pid, delay)
                last[pid] = delay
        waited = {pid: (last[pid] - first[pid]) / 1e9 for pid in first}
        runner = waited.get(runner_pid, 0.0)
        nodes = max((w for pid, w in waited.items() if pid != runner_pid), default=0.0)
        timing = StopTiming(time.monotonic() - t0, runner + nodes, t0 - sent, alive)
        if not alive or timing.own_s > within_s or timing.wall_s > HARD_LIMIT_S:
            return timing
        time.sleep(0.02)


def assert_stopped(proc: subprocess.Popen, code: int, within_s: float = 2.0, signum: int = signal.SIGINT):
    """Once the runner ``proc`` was sent ``signum``: every process of it ends within ``within_s`` of
    the stop path's own time (time_stop: from when the runner takes the signal, less the time its
    processes waited for a CPU; any left are killed, then the test fails naming them and the
    figures) and it exits ``code``; its (stdout, stderr)."""
    timing = time_stop(proc.pid, within_s, signum)
    kill_all(timing.left)
    out, err = proc.communicate(timeout=20)
    assert not timing.left, f"still running: {timing.left}; {timing}"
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


def _progress_step(text: str) -> int:
    """The furthest step a plant log's ``GIMBAL_PROGRESS k n`` lines report (-1: none yet)."""
    furthest = -1
    for line in text.splitlines():
        fields = line.split()
        if len(fields) == 3 and fields[0] == "GIMBAL_PROGRESS" and fields[1].isdigit():
            furthest = max(furthest, int(fields[1]))
    return furthest


def wait_stepping(
    log: Path, timeout_s: float = 60.0, proc: subprocess.Popen | None = None, min_step: int = 0
) -> None:
    """Wait until the plant's log (``<out>/logs/<run>/plant.log`` or composed.log) shows progress,
    at step ``min_step`` or later."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if log.exists() and _progress_step(log.read_text(errors="replace")) >= min_step:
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


def _descendants(pid: int) -> list[int]:
    """Live descendants of ``pid`` (by /proc/*/stat parent ids)."""
    parents: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                ppid = int(Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            parents.setdefault(ppid, []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        kids = parents.get(todo.pop(), [])
        out += kids
        todo += kids
    return out


@dataclass
class BoundedRun:
    """A finished (or killed) command: its result, wall time and the part of it its processes were
    ready to run but waited for a CPU (schedstat run_delay summed over the process tree: the tree's
    steps run one after another here, a parent waiting on its child sleeps)."""

    returncode: int
    stdout: str
    stderr: str
    wall_s: float
    queued_s: float

    @property
    def own_s(self) -> float:
        return self.wall_s - self.queued_s

    def __str__(self) -> str:
        waited = f"{self.queued_s:.1f} s of it waiting for a CPU"
        return f"{self.wall_s:.1f} s wall, {waited}: {self.own_s:.1f} s its own"


def run_bounded(argv: list[str], own_s: float, hard_s: float, **kwargs) -> BoundedRun:
    """Run ``argv`` to its end, killed (its whole tree) once it has taken ``own_s`` of its own time
    (wall less CPU queueing, BoundedRun) or ``hard_s`` of wall time however loaded the machine."""
    import tempfile

    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        proc = subprocess.Popen(argv, stdout=out, stderr=err, text=True, start_new_session=True, **kwargs)
        t0 = time.monotonic()
        first: dict[int, int] = {}
        last: dict[int, int] = {}
        while True:
            for pid in [proc.pid, *_descendants(proc.pid)]:
                delay = _run_delay_ns(pid)
                if delay is not None:
                    first.setdefault(pid, delay)
                    last[pid] = delay
            queued = sum(last[p] - first[p] for p in first) / 1e9
            wall = time.monotonic() - t0
            if proc.poll() is not None or wall - queued > own_s or wall > hard_s:
                break
            time.sleep(0.2)
        if proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
        out.seek(0)
        err.seek(0)
        return BoundedRun(proc.returncode, out.read(), err.read(), wall, queued)


def recorded_diagnostics(bag: Path) -> dict[str, list[tuple[int, str, str, dict[str, str]]]]:
    """Per node: (stamp, level, message, values) of its recorded /diagnostics, in order."""
    from gimbal_ws.recording.reader import iter_decoded, resolve_mcap

    out: dict[str, list] = {}
    for _topic, _t, msg in iter_decoded(resolve_mcap(bag), ["/diagnostics"]):
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        for s in msg.status:
            level = s.level if isinstance(s.level, int) else int.from_bytes(s.level, "little")
            values = {kv.key: kv.value for kv in s.values}
            out.setdefault(s.name.split(": ")[-1], []).append((stamp, level, s.message, values))
    return out
