"""The runner↔node protocol: the one-line reports a node process gives the process that started it
(the graph runner, bench/, tests), defined once: message types, their text form, emit and parse.

Each report is one line ``GIMBAL_<KIND> <payload>``:

========================  =================================================================
``GIMBAL_PROGRESS k n``   the plant is at step k of n (0 = unbounded), about twice a second
``GIMBAL_DONE n wall``    the plant completed n steps in ``wall`` s of stepping (start-up excluded)
``GIMBAL_KILL node k``    the plant has done step k, the step of the scenario's node_kill fault:
                          the runner SIGKILLs ``node`` now (a lockstep plant holds there)
``GIMBAL_FAILED reason``  the plant gave up (a stalled input, an incomplete graph); exit code 1
``GIMBAL_INTERRUPTED k n`` a lockstep plant stopped by a signal at step k of n
``GIMBAL_JITTER p50 p99`` a realtime plant's own tick lateness at exit, µs
``GIMBAL_REALTIME {json}`` a realtime plant's ticks, overruns, wall time, lateness and latency
``GIMBAL_SENT {json}``    a node's per-topic publish counts at exit: {"node": name, "sent": {...}}
``GIMBAL_RECORDED {json}`` the recorder's per-topic counts once it has drained: {topic: n}
========================  =================================================================

Transport: a channel of its own, never the node's stdout, so a node started by hand prints only its
ROS log. The process that starts a node opens a pipe (``Channel``), passes its write end to the
child (``pass_fds``) and names it in the child's environment (``GIMBAL_PROTOCOL_FD=fd:parent pid``);
``emit``
writes each report as one line to that pipe. Without the variable (a node started by hand, by
``gimbal-ws up`` or by ``ros2 run``) ``emit`` writes nothing. ``parse`` ignores any line that is no
report. Plain Python: no rclpy.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import stat
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TextIO


@dataclass(frozen=True)
class Progress:
    step: int
    n_steps: int


@dataclass(frozen=True)
class Done:
    n_steps: int
    wall_s: float


@dataclass(frozen=True)
class Failed:
    reason: str


@dataclass(frozen=True)
class Kill:
    node: str
    step: int


@dataclass(frozen=True)
class Interrupted:
    step: int
    n_steps: int


@dataclass(frozen=True)
class Jitter:
    p50_us: float
    p99_us: float


@dataclass(frozen=True)
class Realtime:
    """A realtime plant's run, once its bounded run is done (just before ``Done``) or at exit:
    ticks, overruns (ticks that woke more than one period after their deadline), wall time of its
    n_steps ticks (None if it did not finish), tick lateness (wake-up minus the tick's absolute
    deadline) and latency (step k's outputs out to its voltage command back), p50/p99/max in µs, and
    the scheduling policy it ran on."""

    ticks: int
    overruns: int
    wall_s: float | None = None
    lateness_p50_us: float | None = None
    lateness_p99_us: float | None = None
    lateness_max_us: float | None = None
    latency_p50_us: float | None = None
    latency_p99_us: float | None = None
    latency_max_us: float | None = None
    scheduling: str | None = None  # the policy the plant's process ran on ("SCHED_FIFO 50", "normal ...")


@dataclass(frozen=True)
class Sent:
    node: str
    sent: dict[str, int]


@dataclass(frozen=True)
class Recorded:
    counts: dict[str, int]


Message = Progress | Done | Kill | Failed | Interrupted | Jitter | Realtime | Sent | Recorded

PREFIX = "GIMBAL_"
KIND = {
    Progress: "GIMBAL_PROGRESS",
    Done: "GIMBAL_DONE",
    Kill: "GIMBAL_KILL",
    Failed: "GIMBAL_FAILED",
    Interrupted: "GIMBAL_INTERRUPTED",
    Jitter: "GIMBAL_JITTER",
    Realtime: "GIMBAL_REALTIME",
    Sent: "GIMBAL_SENT",
    Recorded: "GIMBAL_RECORDED",
}
_BY_KIND = {kind: cls for cls, kind in KIND.items()}


def format_line(msg: Message) -> str:
    """The text form of one report (no newline)."""
    kind = KIND[type(msg)]
    if isinstance(msg, Progress | Interrupted):
        payload = f"{msg.step} {msg.n_steps}"
    elif isinstance(msg, Done):
        payload = f"{msg.n_steps} {msg.wall_s:.3f}"
    elif isinstance(msg, Kill):
        payload = f"{msg.node} {msg.step}"
    elif isinstance(msg, Failed):
        payload = msg.reason.replace("\n", " ")
    elif isinstance(msg, Jitter):
        payload = f"{msg.p50_us:.1f} {msg.p99_us:.1f}"
    elif isinstance(msg, Sent):
        payload = json.dumps({"node": msg.node, "sent": msg.sent})
    elif isinstance(msg, Realtime):
        payload = json.dumps(dataclasses.asdict(msg))
    else:
        payload = json.dumps(msg.counts)
    return f"{kind} {payload}"


def parse(line: str) -> Message | None:
    """The report a line holds, or None for any other line (or a malformed report)."""
    if not line.startswith(PREFIX):
        return None
    kind, _, payload = line.rstrip("\n").partition(" ")
    cls = _BY_KIND.get(kind)
    try:
        if cls is Progress or cls is Interrupted:
            step, n = payload.split()
            return cls(int(step), int(n))
        if cls is Done:
            n, wall = payload.split()
            return Done(int(n), float(wall))
        if cls is Kill:
            node, step = payload.split()
            return Kill(node, int(step))
        if cls is Failed:
            return Failed(payload)
        if cls is Jitter:
            p50, p99 = payload.split()
            return Jitter(float(p50), float(p99))
        if cls is Sent:
            info = json.loads(payload)
            return Sent(str(info["node"]), {str(k): int(v) for k, v in info["sent"].items()})
        if cls is Recorded:
            return Recorded({str(k): int(v) for k, v in json.loads(payload).items()})
        if cls is Realtime:
            return Realtime(**json.loads(payload))
    except (ValueError, KeyError, TypeError, AttributeError):
        return None
    return None


FD_ENV = "GIMBAL_PROTOCOL_FD"  # "fd:parent pid" of the reports' pipe, in a started node's environment
_UNSET = object()
_channel: object = _UNSET  # this process's channel once looked up: a TextIO, or None


def channel() -> TextIO | None:
    """Where this process's reports go: the pipe named by ``FD_ENV`` if it is one (looked up once;
    the variable is then removed, so processes this one starts do not write to it), else None."""
    global _channel
    if _channel is _UNSET:
        _channel = None
        value = os.environ.pop(FD_ENV, "")
        with contextlib.suppress(ValueError, OSError):
            fd_text, _, parent = value.partition(":")
            fd = int(fd_text)
            # Only the pipe our own parent made: a copied environment names a descriptor that,
            # in another process, is something else.
            if fd > 2 and int(parent) == os.getppid() and stat.S_ISFIFO(os.fstat(fd).st_mode):
                os.set_inheritable(fd, False)
                _channel = os.fdopen(fd, "w", buffering=1, encoding="utf-8")
    return _channel  # type: ignore[return-value]


def emit(msg: Message) -> None:
    out = channel()
    if out is None:  # started by hand: nobody reads reports
        return
    try:
        out.write(format_line(msg) + "\n")
        out.flush()
    except (BrokenPipeError, OSError, ValueError):  # the reader is gone: nothing to report to
        pass


class Channel:
    """The reading side, for the process that starts a node: a pipe whose write end the child
    inherits. Start the child with ``env`` merged into its environment and ``pass_fds``, call
    ``started()`` right after (the parent's copy of the write end is closed, so ``lines()`` ends
    when the child and everything that inherited the end have exited)."""

    def __init__(self) -> None:
        self.read_fd, self.write_fd = os.pipe()
        self.env = {FD_ENV: f"{self.write_fd}:{os.getpid()}"}
        self.pass_fds = (self.write_fd,)

    def started(self) -> None:
        if self.write_fd >= 0:
            os.close(self.write_fd)
            self.write_fd = -1

    def lines(self) -> Iterator[str]:
        """Every line the child reports, until it exits (closes the read end at the end)."""
        self.started()
        with os.fdopen(self.read_fd, "r", encoding="utf-8", errors="replace") as f:
            yield from f

    def reports(self) -> Iterator[Message]:
        for line in self.lines():
            report = parse(line)
            if report is not None:
                yield report
