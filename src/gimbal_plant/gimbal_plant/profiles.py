"""Scalar time signals with exact analytic derivatives (SI units), for base motion and commands.

Every signal has ``value(t)`` and ``derivative(t)``; ``both(t)`` returns the pair in one call (the hot
path: base-motion nodes sample at the control rate). Discontinuities (a step, a ramp's corners, a
table's breakpoints) are right-continuous: the value and the derivative at the break are those just
after it. A step's Dirac impulse is NOT part of its derivative (it contributes 0): a rate step of the
base is an instantaneous change of ω_p whose infinite acceleration no sampled model can hold.

Signals serialize to plain JSON-able dicts (``to_spec`` / ``signal_from_spec``) so a node can take
them as one ROS string parameter.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol


class Signal(Protocol):
    def value(self, t: float) -> float: ...
    def derivative(self, t: float) -> float: ...
    def both(self, t: float) -> tuple[float, float]: ...
    def to_spec(self) -> dict[str, Any]: ...


class _FromBoth:
    """``value`` and ``derivative`` of a signal that computes both together in ``both(t)``."""

    __slots__ = ()

    def value(self, t: float) -> float:
        return self.both(t)[0]

    def derivative(self, t: float) -> float:
        return self.both(t)[1]


@dataclass(frozen=True)
class Constant:
    level: float = 0.0

    def value(self, t: float) -> float:
        return self.level

    def derivative(self, t: float) -> float:
        return 0.0

    def both(self, t: float) -> tuple[float, float]:
        return self.level, 0.0

    def to_spec(self) -> dict[str, Any]:
        return {"type": "constant", "level": self.level}


@dataclass(frozen=True)
class Step:
    """``before`` for t < t0, ``after`` from t0 on; derivative 0 everywhere (impulse dropped)."""

    t0: float = 0.0
    before: float = 0.0
    after: float = 1.0

    def value(self, t: float) -> float:
        return self.after if t >= self.t0 else self.before

    def derivative(self, t: float) -> float:
        return 0.0

    def both(self, t: float) -> tuple[float, float]:
        return self.value(t), 0.0

    def to_spec(self) -> dict[str, Any]:
        return {"type": "step", "t0": self.t0, "before": self.before, "after": self.after}


@dataclass(frozen=True)
class Ramp(_FromBoth):
    """``initial`` until t0, then rising with ``slope`` until ``t_end`` (None: forever), then held."""

    t0: float = 0.0
    slope: float = 1.0
    t_end: float | None = None
    initial: float = 0.0

    def __post_init__(self) -> None:
        if self.t_end is not None and self.t_end < self.t0:
            raise ValueError(f"ramp end {self.t_end} s is before its start {self.t0} s")

    def both(self, t: float) -> tuple[float, float]:
        if t < self.t0:
            return self.initial, 0.0
        if self.t_end is not None and t >= self.t_end:
            return self.initial + self.slope * (self.t_end - self.t0), 0.0
        return self.initial + self.slope * (t - self.t0), self.slope

    def to_spec(self) -> dict[str, Any]:
        return {
            "type": "ramp",
            "t0": self.t0,
            "slope": self.slope,
            "t_end": self.t_end,
            "initial": self.initial,
        }


@dataclass(frozen=True)
class Sinusoid(_FromBoth):
    """``offset + amplitude * sin(2π f t + phase)`` (f in Hz, phase in rad)."""

    amplitude: float = 1.0
    frequency_hz: float = 1.0
    phase: float = 0.0
    offset: float = 0.0

    def both(self, t: float) -> tuple[float, float]:
        w = 2.0 * math.pi * self.frequency_hz
        arg = w * t + self.phase
        return self.offset + self.amplitude * math.sin(arg), self.amplitude * w * math.cos(arg)

    def to_spec(self) -> dict[str, Any]:
        return {
            "type": "sinusoid",
            "amplitude": self.amplitude,
            "frequency_hz": self.frequency_hz,
            "phase": self.phase,
            "offset": self.offset,
        }


@dataclass(frozen=True)
class Sum(_FromBoth):
    terms: tuple[Signal, ...] = ()

    def both(self, t: float) -> tuple[float, float]:
        v = d = 0.0
        for term in self.terms:
            tv, td = term.both(t)
            v += tv
            d += td
        return v, d

    def to_spec(self) -> dict[str, Any]:
        return {"type": "sum", "terms": [term.to_spec() for term in self.terms]}


class Tabulated(_FromBoth):
    """Linear interpolation through (time, value) points; derivative = the segment's slope.

    Before the first point and after the last the end values are held (derivative 0). Times must be
    strictly increasing.
    """

    __slots__ = ("times", "values", "_slopes")

    def __init__(self, times: Sequence[float], values: Sequence[float]) -> None:
        times = [float(x) for x in times]
        values = [float(x) for x in values]
        if len(times) != len(values):
            raise ValueError(f"table has {len(times)} times but {len(values)} values")
        if len(times) < 1:
            raise ValueError("table needs at least one point")
        if not all(math.isfinite(x) for x in times + values):
            raise ValueError("table holds a NaN or infinite number")
        for k in range(1, len(times)):
            if not times[k] > times[k - 1]:
                raise ValueError(
                    f"table times must increase strictly (point {k}: {times[k]} after {times[k - 1]})"
                )
        self.times = tuple(times)
        self.values = tuple(values)
        self._slopes = tuple(
            (values[k + 1] - values[k]) / (times[k + 1] - times[k]) for k in range(len(times) - 1)
        )

    def both(self, t: float) -> tuple[float, float]:
        k = bisect_right(self.times, t) - 1  # segment [times[k], times[k+1])
        if k < 0:
            return self.values[0], 0.0
        if k >= len(self._slopes):
            return self.values[-1], 0.0
        slope = self._slopes[k]
        return self.values[k] + slope * (t - self.times[k]), slope

    def to_spec(self) -> dict[str, Any]:
        return {"type": "table", "times": list(self.times), "values": list(self.values)}

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Tabulated) and (self.times, self.values) == (other.times, other.values)

    def __repr__(self) -> str:
        return f"Tabulated({len(self.times)} points, t = {self.times[0]}..{self.times[-1]} s)"


def signal_from_spec(spec: dict[str, Any] | None) -> Signal | None:
    """Inverse of ``to_spec`` (None stays None: an absent signal)."""
    if spec is None:
        return None
    kind = spec.get("type")
    args = {k: v for k, v in spec.items() if k != "type"}
    if kind == "constant":
        return Constant(**args)
    if kind == "step":
        return Step(**args)
    if kind == "ramp":
        return Ramp(**args)
    if kind == "sinusoid":
        return Sinusoid(**args)
    if kind == "sum":
        return Sum(tuple(signal_from_spec(term) for term in args["terms"]))
    if kind == "table":
        return Tabulated(args["times"], args["values"])
    raise ValueError(f"unknown signal type {kind!r} (expected constant, step, ramp, sinusoid, sum, table)")
