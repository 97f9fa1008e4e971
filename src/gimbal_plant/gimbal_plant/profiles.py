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
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Protocol

import numpy as np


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


class _FieldSpec:
    """``to_spec`` of a dataclass signal: its type and its fields in their order, what
    ``signal_from_spec`` passes back to the class as keywords."""

    __slots__ = ()
    KIND: ClassVar[str]

    def to_spec(self) -> dict[str, Any]:
        return {"type": self.KIND, **{f.name: getattr(self, f.name) for f in fields(self)}}


@dataclass(frozen=True)
class Constant(_FieldSpec):
    KIND: ClassVar[str] = "constant"

    level: float = 0.0

    def value(self, t: float) -> float:
        return self.level

    def derivative(self, t: float) -> float:
        return 0.0

    def both(self, t: float) -> tuple[float, float]:
        return self.level, 0.0


@dataclass(frozen=True)
class Step(_FieldSpec):
    """``before`` for t < t0, ``after`` from t0 on; derivative 0 everywhere (impulse dropped)."""

    KIND: ClassVar[str] = "step"

    t0: float = 0.0
    before: float = 0.0
    after: float = 1.0

    def value(self, t: float) -> float:
        return self.after if t >= self.t0 else self.before

    def derivative(self, t: float) -> float:
        return 0.0

    def both(self, t: float) -> tuple[float, float]:
        return self.value(t), 0.0


@dataclass(frozen=True)
class Ramp(_FromBoth, _FieldSpec):
    """``initial`` until t0, then rising with ``slope`` until ``t_end`` (None: forever), then held."""

    KIND: ClassVar[str] = "ramp"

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


@dataclass(frozen=True)
class Sinusoid(_FromBoth, _FieldSpec):
    """``offset + amplitude * sin(2π f t + phase)`` (f in Hz, phase in rad)."""

    KIND: ClassVar[str] = "sinusoid"

    amplitude: float = 1.0
    frequency_hz: float = 1.0
    phase: float = 0.0
    offset: float = 0.0

    def both(self, t: float) -> tuple[float, float]:
        w = 2.0 * math.pi * self.frequency_hz
        arg = w * t + self.phase
        return self.offset + self.amplitude * math.sin(arg), self.amplitude * w * math.cos(arg)


@dataclass(frozen=True)
class Sum(_FromBoth):
    KIND: ClassVar[str] = "sum"

    terms: tuple[Signal, ...] = ()

    def both(self, t: float) -> tuple[float, float]:
        v = d = 0.0
        for term in self.terms:
            tv, td = term.both(t)
            v += tv
            d += td
        return v, d

    def to_spec(self) -> dict[str, Any]:
        return {"type": self.KIND, "terms": [term.to_spec() for term in self.terms]}


class Tabulated(_FromBoth):
    """Linear interpolation through (time, value) points; derivative = the segment's slope.

    Before the first point and after the last the end values are held (derivative 0). Times must be
    strictly increasing.
    """

    KIND: ClassVar[str] = "table"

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
        return {"type": self.KIND, "times": list(self.times), "values": list(self.values)}

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Tabulated) and (self.times, self.values) == (other.times, other.values)

    def __repr__(self) -> str:
        return f"Tabulated({len(self.times)} points, t = {self.times[0]}..{self.times[-1]} s)"


class RandomPhaseSines(_FromBoth):
    """A random signal of a given one-sided power spectral density: a sum of sines with random phases.

    ``freqs_hz`` / ``psd`` tabulate the PSD (SI unit squared per Hz; interpolated linearly in
    log-log between points, as vibration specifications are drawn, linearly where an end is 0).
    Components sit at every multiple of ``resolution_hz`` inside the table's span, each with the
    amplitude sqrt(2 S(f) df) (its mean square S(f) df) and a phase drawn uniformly from
    ``numpy.random.default_rng(seed)``. So the signal's mean square is the PSD's integral, its
    periodogram over 1/resolution_hz seconds is the requested PSD at every component exactly, it is a
    stateless function of time with an exact derivative (what the plant and a base-motion node that
    runs ahead of the clock need), and it repeats every 1/resolution_hz seconds.
    docs/scenarios.md says why this and not filtered noise.
    """

    KIND: ClassVar[str] = "psd"

    __slots__ = ("freqs_hz", "psd", "seed", "resolution_hz", "_w", "_a", "_aw", "_phase")

    def __init__(
        self, freqs_hz: Sequence[float], psd: Sequence[float], seed: int = 0, resolution_hz: float = 0.1
    ) -> None:
        f = [float(x) for x in freqs_hz]
        v = [float(x) for x in psd]
        if len(f) != len(v) or len(f) < 2:
            raise ValueError("a PSD table needs at least two (frequency, PSD) points")
        if not all(math.isfinite(x) for x in f + v) or min(f) <= 0.0 or min(v) < 0.0:
            raise ValueError("PSD table: frequencies must be > 0 and PSD values >= 0, finite")
        if any(not f[k] > f[k - 1] for k in range(1, len(f))):
            raise ValueError("PSD table: frequencies must increase strictly")
        if not (math.isfinite(resolution_hz) and resolution_hz > 0.0):
            raise ValueError(f"PSD resolution must be > 0 Hz; got {resolution_hz}")
        if int(seed) < 0:
            raise ValueError(f"PSD seed must be >= 0; got {seed}")
        self.freqs_hz, self.psd = tuple(f), tuple(v)
        self.seed, self.resolution_hz = int(seed), float(resolution_hz)
        k0 = math.ceil(f[0] / resolution_hz - 1e-9)
        k1 = math.floor(f[-1] / resolution_hz + 1e-9)
        fk = np.arange(max(k0, 1), k1 + 1) * resolution_hz
        if fk.size == 0:
            raise ValueError(f"PSD table spans no multiple of the resolution {resolution_hz:g} Hz")
        s = psd_interpolate(f, v, fk)
        phases = np.random.default_rng(self.seed).uniform(0.0, 2.0 * math.pi, fk.size)
        self._w = 2.0 * math.pi * fk
        self._a = np.sqrt(2.0 * s * resolution_hz)
        self._aw = self._a * self._w
        self._phase = phases

    def both(self, t: float) -> tuple[float, float]:
        arg = self._w * t + self._phase
        return float(np.dot(self._a, np.sin(arg))), float(np.dot(self._aw, np.cos(arg)))

    def components(self) -> tuple[Any, Any, Any]:
        """(frequencies in Hz, amplitudes, phases) of the sines."""
        return self._w / (2.0 * math.pi), self._a, self._phase

    def to_spec(self) -> dict[str, Any]:
        return {
            "type": self.KIND,
            "freqs_hz": list(self.freqs_hz),
            "psd": list(self.psd),
            "seed": self.seed,
            "resolution_hz": self.resolution_hz,
        }

    def __eq__(self, other: object) -> bool:
        return isinstance(other, RandomPhaseSines) and self.to_spec() == other.to_spec()

    def __repr__(self) -> str:
        return (
            f"RandomPhaseSines({len(self._w)} sines, {self.freqs_hz[0]:g}..{self.freqs_hz[-1]:g} Hz, "
            f"seed {self.seed})"
        )


def psd_interpolate(freqs: Sequence[float], values: Sequence[float], at: Any) -> Any:
    """PSD at frequencies ``at`` (array): log-log between table points, linear where an end is 0."""
    f = np.asarray(freqs, dtype=float)
    v = np.asarray(values, dtype=float)
    at = np.asarray(at, dtype=float)
    k = np.clip(np.searchsorted(f, at, side="right") - 1, 0, len(f) - 2)
    f0, f1, v0, v1 = f[k], f[k + 1], v[k], v[k + 1]
    x = (at - f0) / (f1 - f0)
    lin = v0 + x * (v1 - v0)
    with np.errstate(divide="ignore", invalid="ignore"):
        loglog = v0 * np.exp(np.log(at / f0) / np.log(f1 / f0) * np.log(v1 / v0))
    out = np.where((v0 > 0) & (v1 > 0), loglog, lin)
    return np.where((at < f[0]) | (at > f[-1]), 0.0, out)


def signal_from_spec(spec: dict[str, Any] | None) -> Signal | None:
    """Inverse of ``to_spec`` (None stays None: an absent signal)."""
    if spec is None:
        return None
    kind = spec.get("type")
    args = {k: v for k, v in spec.items() if k != "type"}
    cls = SIGNAL_TYPES.get(kind)
    if cls is None:
        raise ValueError(f"unknown signal type {kind!r} (expected {', '.join(KINDS)})")
    if cls is Sum:
        return Sum(tuple(signal_from_spec(term) for term in args["terms"]))
    if cls is Tabulated:
        return Tabulated(args["times"], args["values"])
    return cls(**args)


# The signal kinds by name (each class's KIND): a spec's "type", a scenario's profile key
# (gimbal_ws.scenario.schema).
SIGNAL_TYPES: dict[str, type] = {
    cls.KIND: cls for cls in (Constant, Step, Ramp, Sinusoid, Sum, Tabulated, RandomPhaseSines)
}
KINDS = tuple(SIGNAL_TYPES)
