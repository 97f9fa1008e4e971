"""Following a graph run until its plant is done: its progress, a scenario's node kill at its
simulated step, a node that exits early, a start that never comes, a plant gone silent."""

from __future__ import annotations

import queue
import signal
import time
from collections.abc import Callable, Mapping
from pathlib import Path

from gimbal_common.ros import ports

from gimbal_common import protocol
from gimbal_ws.common.interrupt import RunStop
from gimbal_ws.graph.node_process import NodeProcess

INTERRUPTED = "interrupted"  # supervise's failure when the user's signal stopped the run
STARTUP_S = 60.0  # the graph's start-up, until the plant's first progress report


def supervise(
    procs: Mapping[str, NodeProcess],
    plant: str,
    lines: queue.Queue,
    n_steps: int,
    timeout: float,
    progress: Callable[[int, int], None] | None,
    stop: RunStop | None = None,
) -> tuple[float | None, str | None]:
    """Follow the run until the plant (process ``plant``) is done; return (the plant's wall
    seconds of stepping, None) or (None, why the run failed: ``INTERRUPTED`` once ``stop`` is
    requested)."""
    startup_deadline = time.monotonic() + STARTUP_S
    last_progress = time.monotonic()
    started = False
    while True:
        try:
            name, report = lines.get(timeout=0.2)
        except queue.Empty:
            name, report = None, None
        now = time.monotonic()
        if stop is not None and stop.requested.is_set():
            return None, INTERRUPTED
        if name != plant:
            report = None
        if isinstance(report, protocol.Progress):
            k = report.step
            started, last_progress = True, now
            if progress is not None:
                progress(k, n_steps)
        elif isinstance(report, protocol.Kill):  # a node_kill, at its simulated step
            if progress is not None:
                progress(report.step, n_steps)  # the plant has done that step
            # the nodes of that role, or the process of that name (the composed process)
            victims = [n for n in procs if report.node in (ports.role_of(n), n)]
            for victim in victims or [plant]:  # composed: the one process
                procs[victim].signal(signal.SIGKILL)
            if not victims:
                return None, (
                    f"node {report.node} killed at step {report.step} by the scenario's node_kill"
                    f" fault (composed: with the process of every node)"
                )
        elif isinstance(report, protocol.Done):
            if progress is not None:
                progress(n_steps, n_steps)
            return report.wall_s, None
        elif isinstance(report, protocol.Failed):
            return None, report.reason
        for pname, proc in procs.items():
            code = proc.poll()
            if code is not None:
                culprit = f"{pname} ({Path(proc.popen.args[0]).name})"
                return None, f"node {culprit} exited with code {code} during the run: {proc.tail(3)}"
        if not started and now > startup_deadline:
            return None, f"the graph did not start within {STARTUP_S:.0f} s"
        if started and now - last_progress > timeout + 5.0:
            return None, f"no progress for {timeout + 5.0:.0f} s (plant silent)"
