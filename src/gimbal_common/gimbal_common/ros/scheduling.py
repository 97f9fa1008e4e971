"""Real-time scheduling for a node's process: SCHED_FIFO at a given priority for all its threads.

A realtime plant on a shared machine is preempted by everything else; SCHED_FIFO keeps its timer on
time (bench/: the plant's own p99 period jitter at 1 kHz drops from ~500-800 us to ~200 us on this
2-core VM). It needs CAP_SYS_NICE or an rtprio limit (``ulimit -r``, /etc/security/limits.conf);
without them the node keeps running at normal priority and says why. All threads of the process
are moved, since rclpy's EventsExecutor runs its timers on a thread of its own.
"""

from __future__ import annotations

import contextlib
import os


def set_fifo_priority(priority: int) -> str | None:
    """Move every thread of this process to SCHED_FIFO at ``priority`` (1..99); None on success,
    else the reason it was refused."""
    if not hasattr(os, "sched_setscheduler"):
        return "this platform has no sched_setscheduler"
    lo, hi = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
    if not lo <= priority <= hi:
        return f"priority must be in {lo}..{hi}, got {priority}"
    try:
        tids = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        tids = [0]
    try:
        for tid in tids:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        return "not permitted (needs CAP_SYS_NICE or an rtprio limit, e.g. ulimit -r)"
    except OSError as exc:
        return exc.strerror or str(exc)
    return None


def fifo_threads(pid: int) -> tuple[int, int]:
    """(threads on SCHED_FIFO, all threads) of process ``pid`` (for tests and diagnostics)."""
    tids = [int(t) for t in os.listdir(f"/proc/{pid}/task")]
    fifo = 0
    for tid in tids:
        with contextlib.suppress(OSError):  # the thread ended meanwhile
            fifo += os.sched_getscheduler(tid) == os.SCHED_FIFO
    return fifo, len(tids)
