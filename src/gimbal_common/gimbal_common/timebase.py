"""Simulation time from the integer step index (docs/architecture.md: never accumulated)."""

from __future__ import annotations

import math


def step_time(k: int, dt: float) -> float:
    """t_k = k * dt, s."""
    return k * dt


def step_count(duration: float, dt: float) -> int:
    """Number of steps of length dt that cover duration (a duration within 1e-9 dt of a whole
    number of steps counts as that number)."""
    if not (dt > 0.0 and math.isfinite(dt)):
        raise ValueError(f"dt must be a positive finite number, got {dt!r}")
    if not (duration >= 0.0 and math.isfinite(duration)):
        raise ValueError(f"duration must be a non-negative finite number, got {duration!r}")
    return math.ceil(duration / dt - 1e-9)
