"""Real-time scheduling for a node's process: SCHED_FIFO at a given priority for all its threads,
bounded so that a runaway cannot keep a CPU.

A realtime graph on a shared machine is preempted by everything else: under the normal policy a
1 kHz plant that needs half a core waits for the CPU behind every other runnable process (with the
load average at 17-21 on this 2-core machine the composed graph fell 4-10 s behind in 10 s; on
SCHED_FIFO it kept time with 2-5 % of its ticks late: docs/realtime.md). SCHED_FIFO needs
CAP_SYS_NICE or an rtprio limit (``ulimit -r``, /etc/security/limits.conf); without them the node
keeps running at normal priority and says why. All threads of the process are moved, since the
executor and Fast DDS run threads of their own (threads started later inherit the policy).

The bound: a SCHED_FIFO thread that never blocks keeps its CPU from every normal process, and
where the kernel's real-time throttling is off (``kernel.sched_rt_runtime_us`` equal to the
period, as on some VMs) for good. ``RLIMIT_RTTIME`` caps the CPU a thread of the process may take
on a real-time policy without blocking: past ``RT_SOFT_LIMIT_US`` the kernel sends SIGXCPU, on
which the process goes back to the normal policy for the rest of its life and says so; past
``RT_HARD_LIMIT_US`` (a handler that could not run) it is killed. A 1 kHz node blocks every period,
far below either.

Lockstep has the opposite need (``batch_middleware_threads``): no deadline, only a step's messages,
each of which wakes a Fast DDS thread (the shared-memory receiver, the event thread that restarts
and cancels a reliable writer's heartbeat timer per sample and acknowledgement). Under the normal
policy each wake-up preempts the thread that caused it, on the CPU the two share (bench/README.md,
"One process per node: where a step's time goes").
"""

from __future__ import annotations

import contextlib
import os
import resource
import signal
import sys

RT_SOFT_LIMIT_US = 500_000  # CPU without blocking before SIGXCPU (back to normal priority)
RT_HARD_LIMIT_US = 2_000_000  # ... before SIGKILL
NORMAL = "normal"
_demoted = False  # SIGXCPU came: this process is back on the normal policy


def _threads() -> list[int]:
    try:
        return [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        return [0]


def set_fifo_priority(priority: int) -> str | None:
    """Move every thread of this process to SCHED_FIFO at ``priority`` (1..99), bounded by
    ``RLIMIT_RTTIME`` (a runaway falls back to normal priority); None on success, else the reason
    it was refused."""
    if not hasattr(os, "sched_setscheduler"):
        return "this platform has no sched_setscheduler"
    lo, hi = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
    if not lo <= priority <= hi:
        return f"priority must be in {lo}..{hi}, got {priority}"
    if hasattr(resource, "RLIMIT_RTTIME"):
        with contextlib.suppress(ValueError, OSError):  # keep a lower limit that is already set
            soft, hard = resource.getrlimit(resource.RLIMIT_RTTIME)
            cap = RT_HARD_LIMIT_US if hard == resource.RLIM_INFINITY else min(hard, RT_HARD_LIMIT_US)
            resource.setrlimit(resource.RLIMIT_RTTIME, (min(RT_SOFT_LIMIT_US, cap), cap))
        with contextlib.suppress(ValueError):  # (only the main thread may set a handler)
            signal.signal(signal.SIGXCPU, _runaway)
    try:
        for tid in _threads():
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        return "not permitted (needs CAP_SYS_NICE or an rtprio limit, e.g. ulimit -r)"
    except OSError as exc:
        return exc.strerror or str(exc)
    return None


# Fast DDS names the threads it starts dds.<job>.<n>: dds.ev (timed events), dds.shm (a shared-memory
# port's receiver), dds.udp (a UDP receiver), ...
MIDDLEWARE_THREAD_PREFIX = "dds."


def batch_middleware_threads() -> int:
    """Move this process's Fast DDS threads (``MIDDLEWARE_THREAD_PREFIX``) to SCHED_BATCH; returns
    how many. A SCHED_BATCH thread that wakes up does not preempt the running thread: it runs when
    that one blocks (a lockstep node waiting for its next input) or at the scheduler's tick, and
    several wake-ups before it runs are one switch (what it saves the one-process-per-node lockstep
    graph: bench/README.md). Threads started later keep the normal policy; a thread that ended
    meanwhile, or a platform without SCHED_BATCH, is left alone."""
    if not hasattr(os, "SCHED_BATCH"):
        return 0
    moved = 0
    for tid in _threads():
        try:
            with open(f"/proc/self/task/{tid}/comm") as f:
                name = f.read().strip()
            if name.startswith(MIDDLEWARE_THREAD_PREFIX):
                os.sched_setscheduler(tid, os.SCHED_BATCH, os.sched_param(0))
                moved += 1
        except OSError:
            continue
    return moved


def set_normal_priority() -> None:
    """Every thread of this process back to the normal policy."""
    for tid in _threads():
        with contextlib.suppress(OSError):
            os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))


def _runaway(_signum: int, _frame) -> None:
    global _demoted
    _demoted = True
    set_normal_priority()
    print(
        f"a real-time thread ran {RT_SOFT_LIMIT_US / 1e6:g} s without blocking: back to normal priority",
        file=sys.stderr,
        flush=True,
    )


def enter_realtime(priority: int) -> str:
    """SCHED_FIFO ``priority`` for this process (0: leave it alone); the policy that runs, as a
    phrase for /diagnostics and the run's report ("SCHED_FIFO 50", or "normal: ...")."""
    if not priority:
        return f"{NORMAL} (realtime_priority 0)"
    refused = set_fifo_priority(priority)
    return f"{NORMAL}: SCHED_FIFO {priority} refused, {refused}" if refused else f"SCHED_FIFO {priority}"


def policy_now(entered: str) -> str:
    """``entered`` (what ``enter_realtime`` said), and whether a runaway sent the process back."""
    if _demoted:
        return f"{entered}, then {NORMAL}: a thread ran {RT_SOFT_LIMIT_US / 1e6:g} s without blocking"
    return entered


def fifo_threads(pid: int) -> tuple[int, int]:
    """(threads on SCHED_FIFO, all threads) of process ``pid`` (for tests and diagnostics)."""
    tids = [int(t) for t in os.listdir(f"/proc/{pid}/task")]
    fifo = 0
    for tid in tids:
        with contextlib.suppress(OSError):  # the thread ended meanwhile
            fifo += os.sched_getscheduler(tid) == os.SCHED_FIFO
    return fifo, len(tids)
