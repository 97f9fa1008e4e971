"""The one lifecycle of every process gimbal-ws starts: a run's nodes and recorder, ``up``'s nodes,
recorder, Foxglove bridge and graph daemon, ``daemon start``'s daemon, the fork server.

* ``start``: a session of its own (a terminal's Ctrl-C reaches only its owner, which stops it in
  order), stdin closed, tied to its owner (``gimbal_common.ros.lifeline``: it stops itself when
  the owner dies, however) unless it is meant to outlive it (``tied=False``).
* ``Process``: one started process (a ``subprocess.Popen``, or anything with its ``poll``,
  ``wait(timeout)`` and ``send_signal``, e.g. a fork server's child) and the threads that read its
  output: signal its process group, wait (always bounded), kill.
* ``stop`` / ``await_exit`` / ``stop_in_stages``: the staged stop. SIGINT to a group at once, each
  process its grace, then SIGKILL. A second user signal (``hurry``, ``gimbal_ws.common.interrupt``)
  is passed on (a recorder then closes its bag with what it has) and cuts every grace left to
  ``HURRY_GRACE_S``.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import IO, Any

from gimbal_common.ros.lifeline import child_env

STOP_GRACE_S = 10.0  # a process's clean stop (a recorder's drain included), then SIGKILL
INTERRUPT_GRACE_S = 5.0  # after the user's SIGINT/SIGTERM (measured: every node is gone in < 2 s)
HURRY_GRACE_S = 0.5  # after a second signal: a recorder closes what it has, then SIGKILL
REAP_S = 5.0  # a SIGKILLed process is reaped within this
JOIN_S = 2.0  # the threads that read a process's output end within this once it has exited
POLL_S = 0.05  # a stop sees each exit within this


SAFE_PATH = "-P"  # no working directory on the module's import path (Python 3.11's -P)


def python_module(module: str, *args: str) -> list[str]:
    """The command line of ``python -P -m module args`` with this Python: without ``-P``, ``-m`` puts
    the working directory first on the import path, so a ``gimbal_ws`` there (another checkout)
    would run in place of the installed one."""
    return [sys.executable, SAFE_PATH, "-m", module, *args]


def start(
    argv: Sequence[str],
    env: Mapping[str, str],
    *,
    stdout: int | IO[Any] | None = subprocess.DEVNULL,
    pass_fds: Sequence[int] = (),
    tied: bool = True,
    text: bool = False,
) -> subprocess.Popen:
    """Start ``argv`` with ``env`` in a session of its own; its stderr goes with its stdout (None:
    both this process's own)."""
    return subprocess.Popen(
        list(argv),
        env=child_env(dict(env)) if tied else dict(env),
        stdout=stdout,
        stderr=subprocess.STDOUT if stdout is not None else None,
        stdin=subprocess.DEVNULL,
        pass_fds=tuple(pass_fds),
        start_new_session=True,
        text=text,
    )


@dataclass(eq=False)
class Process:
    """A started process under a name; ``readers``: the threads that take its output."""

    name: str
    popen: Any  # subprocess.Popen, or a spawner.ForkedProcess
    readers: list[threading.Thread] = field(default_factory=list)

    def read_with(self, target, *args: Any) -> None:
        """Run ``target(*args)`` on a thread of its own that ends with the process's output."""
        thread = threading.Thread(target=target, args=args, name=f"read-{self.name}", daemon=True)
        self.readers.append(thread)
        thread.start()

    def signal(self, signum: int = signal.SIGINT) -> None:
        """``signum`` to the process (started by ``start``: to its whole process group)."""
        if self.popen.poll() is not None:
            return
        if isinstance(self.popen, subprocess.Popen):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.popen.pid, signum)
        else:
            self.popen.send_signal(signum)

    @property
    def running(self) -> bool:
        return self.popen.poll() is None

    def poll(self) -> int | None:
        return self.popen.poll()

    def wait(self, timeout: float) -> int | None:
        """Its exit code once it has exited within ``timeout`` s (its output read to the end),
        else None."""
        try:
            code = self.popen.wait(timeout=max(0.0, timeout))
        except subprocess.TimeoutExpired:
            return None
        for thread in self.readers:
            thread.join(timeout=JOIN_S)
        return code

    def kill(self) -> int:
        """SIGKILL, reaped within REAP_S; its exit code (-9 once killed)."""
        self.signal(signal.SIGKILL)
        code = self.wait(REAP_S)
        return -signal.SIGKILL if code is None else code


@dataclass
class Stopped:
    """How a group stopped: each one's exit code (-9: killed) and seconds from its stop signal
    to its exit."""

    codes: dict[str, int] = field(default_factory=dict)
    took: dict[str, float] = field(default_factory=dict)

    def update(self, other: Stopped) -> None:
        self.codes.update(other.codes)
        self.took.update(other.took)


def await_exit(
    deadlines: Mapping[Process, float],
    hurry: threading.Event | None = None,
    signum: int = signal.SIGINT,
    since: float | None = None,
) -> Stopped:
    """Wait for these signalled processes to exit, each until its deadline (``hurry`` set: the
    signal again, and HURRY_GRACE_S from then), then SIGKILL it. ``took`` counts from ``since``
    (default: now)."""
    t0 = time.monotonic() if since is None else since
    deadlines = dict(deadlines)
    out = Stopped()
    hurried = False
    while len(out.codes) < len(deadlines):
        for proc, deadline in deadlines.items():
            if proc.name not in out.codes:
                code = proc.wait(min(POLL_S / len(deadlines), max(0.0, deadline - time.monotonic())))
                if code is not None:
                    out.codes[proc.name], out.took[proc.name] = code, time.monotonic() - t0
        if not hurried and hurry is not None and hurry.is_set():
            hurried = True
            for proc in deadlines:
                if proc.name not in out.codes:
                    proc.signal(signum)
                    deadlines[proc] = min(deadlines[proc], time.monotonic() + HURRY_GRACE_S)
        for proc, deadline in deadlines.items():
            if proc.name not in out.codes and time.monotonic() >= deadline:
                out.codes[proc.name], out.took[proc.name] = proc.kill(), time.monotonic() - t0
    return out


def stop(
    procs: Iterable[Process],
    grace: float = STOP_GRACE_S,
    hurry: threading.Event | None = None,
    signum: int = signal.SIGINT,
    graces: Mapping[str, float] | None = None,
) -> Stopped:
    """Stop these processes together: ``signum`` to all at once, each ``grace`` s to exit (see
    ``await_exit``; ``graces``: a longer or shorter one for a process by name). One that has
    exited already keeps its code."""
    t0 = time.monotonic()
    group = list(procs)
    for proc in group:
        proc.signal(signum)
    graces = graces or {}
    return await_exit({proc: t0 + graces.get(proc.name, grace) for proc in group}, hurry, signum, since=t0)


def stop_in_stages(
    procs: Mapping[str, Process],
    stages: Sequence[tuple[Sequence[str], float]],
    hurry: threading.Event | None = None,
) -> Stopped:
    """Stop ``procs`` stage by stage, each stage (names, grace in s) together (``stop``); a name
    that is not in ``procs`` is skipped. One after the other, the six processes of
    ``up --foxglove --record`` could take six graces."""
    out = Stopped()
    for names, grace in stages:
        out.update(stop([procs[n] for n in names if n in procs], grace, hurry))
    return out
