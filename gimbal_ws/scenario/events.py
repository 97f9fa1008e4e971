"""The timed events of a scenario: where in the file each one is and when it starts (s).

An event is what a scenario makes happen at a time of the run: a step's ``at`` and a ramp's
``start`` in a command, a base-motion axis or a disturbance torque (inside sums too), and a fault's
``at``. One that starts at or after the run's end never happens, so the load refuses it.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from pydantic import BaseModel

from gimbal_ws.scenario.schema import ScenarioSpec

Path = tuple[str | int, ...]


def timed_events(spec: ScenarioSpec) -> Iterator[tuple[Path, float]]:
    """(field path, start time) of every timed event of ``spec``, in the schema's field order."""
    for channel in type(spec.commands).model_fields:
        yield from _section_events(getattr(spec.commands, channel), ("commands", channel))
    for section in ("angular_rate", "linear_accel"):
        yield from _section_events(getattr(spec.base, section), ("base", section))
    yield from _section_events(spec.disturbance_torque, ("disturbance_torque",))
    for i, fault in enumerate(spec.faults):
        yield ("faults", i, "at"), fault.at


def _section_events(section: BaseModel, loc: Path) -> Iterator[tuple[Path, float]]:
    """The events of a section whose every field is a profile (or None)."""
    for name in type(section).model_fields:
        yield from _profile_events(getattr(section, name), (*loc, name))


def _profile_events(profile: Any, loc: Path) -> Iterator[tuple[Path, float]]:
    """The steps and ramp starts of one profile (a schema Profile, or None), its sums' terms too."""
    if profile is None:
        return
    if profile.step is not None:
        yield (*loc, "step", "at"), profile.step.at
    if profile.ramp is not None:
        yield (*loc, "ramp", "start"), profile.ramp.start
    for i, term in enumerate(profile.sum or ()):
        yield from _profile_events(term, (*loc, "sum", i))
