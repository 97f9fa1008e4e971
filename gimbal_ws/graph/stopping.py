"""Stopping a graph run's processes, in the order that keeps its recording whole
(``gimbal_ws.common.process`` does each stage: signal, grace, SIGKILL, a second signal's hurry).

* A completed run (``stop_completed``): the recorder first. The graph is idle (lockstep: the plant
  is done; realtime: the plant's /clock has stopped, and every other node runs on it), so it drains
  what is in flight and finalizes; stopping a publisher first would drop its unacknowledged
  samples. Then every other node at once, as soon as the recorder has drained (it reports its
  counts and takes nothing more: ``recording.recorder_node``), while it closes the bag.
* A failed run (``stop_failed``): the graph may still be running (a realtime plant ticks on), so
  the plant (the time source) stops first, then everything else at once; the recorder drains
  until quiet.
* An interrupted run (``stop_interrupted``): everything at once (each node stops within a spin,
  the recorder drains until quiet and finalizes the bag), INTERRUPT_GRACE_S each, but the recorder
  STOP_GRACE_S: its drain ends within INTERRUPT_GRACE_S (``recorder_node.stop_drain_s``), and the
  rest of its grace is for the bag's close on a loaded machine (a recorder killed before it has
  closed leaves an MCAP without its summary).
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Mapping

from gimbal_ws.common import process
from gimbal_ws.common.process import INTERRUPT_GRACE_S, STOP_GRACE_S, Stopped
from gimbal_ws.graph.node_process import NodeProcess

DRAINED_POLL_S = 0.02  # the recorder's drained report is seen within this


def stop_completed(
    procs: Mapping[str, NodeProcess], recorder: str, hurry: threading.Event | None = None
) -> Stopped:
    """The recorder (process ``recorder``) first, then the others once it has drained."""
    t0 = time.monotonic()
    deadlines: dict[process.Process, float] = {}
    rec = procs[recorder]
    if rec.running:
        rec.signal(signal.SIGINT)
        deadlines[rec] = t0 + STOP_GRACE_S
        while rec.running and not rec.drained.wait(DRAINED_POLL_S) and time.monotonic() < deadlines[rec]:
            if hurry is not None and hurry.is_set():
                break
    out = Stopped()
    for name, proc in procs.items():
        if proc in deadlines:
            continue
        code = proc.poll()
        if code is not None:
            out.codes[name], out.took[name] = code, 0.0
        else:
            proc.signal(signal.SIGINT)
            deadlines[proc] = time.monotonic() + STOP_GRACE_S
    out.update(process.await_exit(deadlines, hurry, since=t0))
    return out


def stop_failed(
    procs: Mapping[str, NodeProcess], plant: str, recorder: str, hurry: threading.Event | None = None
) -> Stopped:
    """The plant (process ``plant``) first, unless it records too (composed), then the rest."""
    out = Stopped()
    if plant in procs and plant != recorder and procs[plant].running:
        out.update(process.stop([procs[plant]], STOP_GRACE_S, hurry))
    for name, proc in procs.items():
        code = proc.poll()
        if name not in out.codes and code is not None:
            out.codes[name], out.took[name] = code, 0.0
    out.update(stop_interrupted({n: p for n, p in procs.items() if n not in out.codes}, recorder, hurry))
    return out


def stop_interrupted(
    procs: Mapping[str, NodeProcess], recorder: str, hurry: threading.Event | None = None
) -> Stopped:
    """SIGINT to every process at once, INTERRUPT_GRACE_S each and STOP_GRACE_S the recorder
    (process ``recorder``; a second signal: passed on, and HURRY_GRACE_S), then SIGKILL."""
    return process.stop(procs.values(), INTERRUPT_GRACE_S, hurry, graces={recorder: STOP_GRACE_S})
