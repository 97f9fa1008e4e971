"""How much of its planned run a recording holds: every step, or a run cut short (Ctrl-C, a
node_kill, a failure) and where.

Read from the MCAP summary alone (no message decoded): the steps recorded are the messages of the
step topic (one per plant step), the steps planned the ``run`` record's ``n_steps``. In lockstep a
completed run records every step (a lost message fails it), so fewer is a run cut short; a
completed realtime run may lose a few messages, and its recording then holds the ``realtime``
record the runner writes only once the run is done: without it, fewer steps is a run cut short.
A recording without a planned ``n_steps`` (``gimbal-ws record``, ``up --record``) is never said to be
cut short.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from gimbal_common.ros.ports import STEP_TOPIC

from gimbal_ws.common.errors import UserError
from gimbal_ws.recording.reader import RunSummary, read_summary
from gimbal_ws.rundata.layout import RunMeta


@dataclass(frozen=True)
class Extent:
    """The steps a recording holds against those its run planned."""

    steps: int  # plant steps recorded
    planned: int  # the run's n_steps (0: not said)
    dt: float  # control period, s (NaN: not said)
    duration: float  # planned, s (NaN: not said)
    cut_short: bool

    @property
    def recorded_s(self) -> float:
        """Simulated time the recording reaches, s (NaN without a dt)."""
        return self.steps * self.dt

    def line(self) -> str:
        """``cut short: 136 of 3000 steps, 0.136 of 3 s`` ("" for a complete run)."""
        if not self.cut_short:
            return ""
        text = f"cut short: {self.steps} of {self.planned} steps"
        if math.isfinite(self.recorded_s) and math.isfinite(self.duration):
            text += f", {self.recorded_s:.6g} of {self.duration:g} s"
        return text

    def as_dict(self) -> dict[str, float | int | bool]:
        return {
            "steps": self.steps,
            "n_steps": self.planned,
            "recorded_s": self.recorded_s,
            "duration_s": self.duration,
            "cut_short": self.cut_short,
        }


def extent_of(summary: RunSummary) -> Extent:
    """The extent of the recording ``summary`` describes (``read_summary``)."""
    counts = {t.name: t.count for t in summary.topics}
    steps = int(counts.get(STEP_TOPIC, 0))
    record = summary.metadata.get("run", {})
    try:
        run = RunMeta.from_record(record)
    except ValueError:  # a run record this version cannot read: say nothing of its plan
        run = RunMeta()
    cut = steps < run.n_steps
    if run.time_mode == "realtime" and "realtime" in summary.metadata:
        cut = False  # completed: a few messages lost are the run's report, not a cut
    return Extent(steps, run.n_steps, run.dt, run.duration, cut)


def recorded_steps(bag: Path | str) -> int | None:
    """The plant steps the recording at ``bag`` holds; None if there is none to read (a run never
    started, or a process killed before it closed its file)."""
    try:
        summary = read_summary(bag)
    except UserError:
        return None
    return extent_of(summary).steps
