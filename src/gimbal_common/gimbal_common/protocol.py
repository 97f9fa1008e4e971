"""The runner↔node protocol: the one-line reports a node process gives the process that started it
(the graph runner, bench/, tests), defined once: message types, their text form, emit and parse.

Each report is one line ``GIMBAL_<KIND> <payload>``:

========================  =================================================================
``GIMBAL_PROGRESS k n``   the plant is at step k of n (0 = unbounded), about twice a second
``GIMBAL_DONE n wall``    the plant completed n steps in ``wall`` s of stepping (start-up excluded)
``GIMBAL_FAILED reason``  the plant gave up (a stalled input, an incomplete graph); exit code 1
``GIMBAL_INTERRUPTED k n`` a lockstep plant stopped by a signal at step k of n
``GIMBAL_JITTER p50 p99`` a realtime plant's own period jitter at exit, µs
``GIMBAL_REALTIME {json}`` a realtime plant's ticks, overruns, wall time and jitter at exit
``GIMBAL_SENT {json}``    a node's per-topic publish counts at exit: {"node": name, "sent": {...}}
``GIMBAL_RECORDED {json}`` the recorder's per-topic counts once its bag is closed: {topic: n}
========================  =================================================================

Transport: ``emit`` writes to ``channel()`` (the process's stdout, flushed per line); the reader
gets lines from wherever that goes and hands each to ``parse``, which ignores any other line (log
output shares the stream). To move the reports to a channel of their own, change ``channel`` (and
the runner's reading side) and nothing else. Plain Python: no rclpy.
"""

from __future__ import annotations

import dataclasses
import json
import sys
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
class Interrupted:
    step: int
    n_steps: int


@dataclass(frozen=True)
class Jitter:
    p50_us: float
    p99_us: float


@dataclass(frozen=True)
class Realtime:
    """A bounded realtime plant's run at exit: ticks, overruns (ticks more than one period after
    the previous), wall time of its n_steps ticks (None if it did not finish) and period jitter."""

    ticks: int
    overruns: int
    wall_s: float | None = None
    jitter_p50_us: float | None = None
    jitter_p99_us: float | None = None


@dataclass(frozen=True)
class Sent:
    node: str
    sent: dict[str, int]


@dataclass(frozen=True)
class Recorded:
    counts: dict[str, int]


Message = Progress | Done | Failed | Interrupted | Jitter | Realtime | Sent | Recorded

PREFIX = "GIMBAL_"
KIND = {
    Progress: "GIMBAL_PROGRESS",
    Done: "GIMBAL_DONE",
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


def channel() -> TextIO:
    """Where this process's reports go (the transport, in one place)."""
    return sys.stdout


def emit(msg: Message) -> None:
    out = channel()
    out.write(format_line(msg) + "\n")
    out.flush()
