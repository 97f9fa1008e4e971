"""Where each process of a multi-process run may run: the plant's loop on one CPU (``cpu_plan``),
set on a process's threads right after it is started (``pin``)."""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence

from gimbal_common.ros import ports


def cpu_plan(names: Iterable[str], slot: int, allowed: Sequence[int]) -> dict[str, set[int]]:
    """Where each process of a multi-process run may run (empty: anywhere).

    The plant and the nodes that alternate strictly with it within a step (each waits for the
    other's messages: ``NodeSpec.loop_cpu``, the controllers) share one CPU: a hop between them
    then wakes a process on the CPU it is on, cache-warm, with no cross-CPU wake-up. The recorder,
    base-motion and gyro nodes are off the loop's critical path and get the other CPUs. ``slot``
    (the run's ROS domain, unique among concurrent runs on the machine) picks the loop's CPU, so
    parallel runs spread over the CPUs. bench/ measured the effect in paired runs. Fewer than two
    CPUs: no pinning."""
    cpus = sorted(allowed)
    if len(cpus) < 2:
        return {}
    loop = {cpus[slot % len(cpus)]}
    rest = set(cpus) - loop
    on_loop = {n for n in names if ports.role_of(n) in ports.NODES and ports.spec_of(n).loop_cpu}
    return {n: loop if n in on_loop else rest for n in names}


def allowed_cpus() -> list[int]:
    """The CPUs this process may run on (empty where the platform does not say)."""
    return sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []


def pin(pid: int, cpus: set[int]) -> None:
    """Set the CPU affinity of every thread ``pid`` has (threads it starts later inherit it). Called
    right after the fork, while the child is still starting Python; a process that is already gone
    or a platform without affinity runs unpinned."""
    try:
        for tid in os.listdir(f"/proc/{pid}/task"):
            os.sched_setaffinity(int(tid), cpus)
    except (OSError, AttributeError):
        pass


def cores_needed(composed: bool) -> int:
    """CPUs a real-time graph needs to hold real time. One process per node: its loop's CPU (plant
    and controllers), one for the gyro and base motion, one for the recorder; on two CPUs (the
    loop's and one for the rest, ``cpu_plan``'s smallest split) it did not hold (docs/realtime.md:
    13-16 % of its ticks late on a quiet 2-core machine, about 1.6 cores busy). The composed graph:
    the CPU of its one thread, and one more: two of them at once on two CPUs had more of their
    ticks late than one after the other (2.5-2.7 % against 2.1 %; at normal priority 3.1-4.1 %),
    each graph's ticks waiting behind the other's and the machine's other work."""
    return 2 if composed else 3


def cpu_count() -> int:
    """The CPUs this process may run on (the whole machine where the platform does not say)."""
    return len(allowed_cpus()) or os.cpu_count() or 1
