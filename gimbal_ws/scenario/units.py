"""Physical quantities with explicit units, converted to SI.

Canonical form in scenario files: a string ``"<number> <unit>"`` (``"10 deg/s"``, ``"100 g"``). The
mapping form ``{value: 10, unit: deg/s}`` is accepted too. A dimension is (base, power of time):
``deg/s`` is (angle, -1), ``g`` and ``m/s^2`` are (length, -2), ``Hz`` is (none, -1), ``s`` (none, 1).
Times and frequencies may also be bare numbers (s, Hz); angles, rates and accelerations may not
(a bare ``10`` could be deg or rad).
"""

from __future__ import annotations

import math
import re
from typing import Any

G0 = 9.80665  # standard gravity, m/s^2

Dim = tuple[str, int]

ANGLE: Dim = ("angle", 0)
ANGULAR_RATE: Dim = ("angle", -1)
ANGULAR_ACCEL: Dim = ("angle", -2)
LENGTH: Dim = ("length", 0)
LINEAR_ACCEL: Dim = ("length", -2)
TIME: Dim = ("none", 1)
FREQUENCY: Dim = ("none", -1)
TORQUE: Dim = ("torque", 0)

_NUMERATORS: dict[str, tuple[str, float, int]] = {
    # name: (base, factor to SI, extra time power)
    "rad": ("angle", 1.0, 0),
    "mrad": ("angle", 1e-3, 0),
    "urad": ("angle", 1e-6, 0),
    "deg": ("angle", math.pi / 180.0, 0),
    "m": ("length", 1.0, 0),
    "mm": ("length", 1e-3, 0),
    "um": ("length", 1e-6, 0),
    "g": ("length", G0, -2),
    "s": ("none", 1.0, 1),
    "ms": ("none", 1e-3, 1),
    "us": ("none", 1e-6, 1),
    "Hz": ("none", 1.0, -1),
    "N m": ("torque", 1.0, 0),
    "N*m": ("torque", 1.0, 0),
    "Nm": ("torque", 1.0, 0),
    "mN m": ("torque", 1e-3, 0),
    "mN*m": ("torque", 1e-3, 0),
    "mNm": ("torque", 1e-3, 0),
}
_TIME_DENOMINATORS = {"s": 1.0, "ms": 1e-3}

_NAMES = {
    ANGLE: "an angle",
    ANGULAR_RATE: "an angular rate",
    ANGULAR_ACCEL: "an angular acceleration",
    LENGTH: "a length",
    ("length", -1): "a speed",
    LINEAR_ACCEL: "a linear acceleration",
    ("length", -3): "a jerk",
    TIME: "a time",
    FREQUENCY: "a frequency",
    TORQUE: "a torque",
    ("torque", -1): "a torque rate",
}
EXAMPLES = {
    ANGLE: ("deg", "rad", "mrad"),
    ANGULAR_RATE: ("deg/s", "rad/s"),
    ANGULAR_ACCEL: ("deg/s^2", "rad/s^2"),
    LENGTH: ("m", "mm"),
    LINEAR_ACCEL: ("m/s^2", "g"),
    ("length", -3): ("m/s^3", "g/s"),
    TIME: ("s", "ms", "us"),
    FREQUENCY: ("Hz",),
    TORQUE: ("N m", "mN m"),
    ("torque", -1): ("N m/s",),
}

_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([^\s].*?)?\s*$")
_POWER = re.compile(r"^(?P<base>[A-Za-z]+)(?:(?:\^|\*\*)(?P<p>\d)|(?P<u>[²³]))?$")


class UnitError(ValueError):
    """A quantity that is missing its unit, has an unknown unit, or one of the wrong dimension."""


def dimension_name(dim: Dim) -> str:
    return _NAMES.get(dim, f"a quantity of dimension {dim}")


def expected(dim: Dim) -> str:
    units = EXAMPLES.get(dim, ())
    example = f'"10 {units[0]}"' if units else ""
    return f"{dimension_name(dim)} with a unit ({' or '.join(units)}), e.g. {example}"


def parse_unit(unit: str) -> tuple[Dim, float]:
    """``"deg/s^2"`` -> ((angle, -2), pi/180). Raises UnitError for an unknown unit."""
    parts = [p.strip() for p in unit.strip().split("/")]
    if not parts[0] or parts[0] not in _NUMERATORS:
        raise UnitError(f"unknown unit {unit!r}")
    base, factor, tpow = _NUMERATORS[parts[0]]
    for denom in parts[1:]:
        m = _POWER.match(denom)
        if not m or m.group("base") not in _TIME_DENOMINATORS:
            raise UnitError(f"unknown unit {unit!r} (only time may divide: /s, /s^2, /ms)")
        power = int(m.group("p")) if m.group("p") else {"²": 2, "³": 3}.get(m.group("u") or "", 1)
        factor /= _TIME_DENOMINATORS[m.group("base")] ** power
        tpow -= power
    return (base, tpow), factor


def parse_psd_unit(unit: str) -> tuple[Dim, float]:
    """A power spectral density unit, ``(deg/s)^2/Hz``, ``g^2/Hz``, ``(m/s^2)^2/Hz``: the dimension of
    the quantity and the factor to SI^2/Hz. Raises UnitError otherwise."""
    text = unit.strip().replace(" ", "")
    m = re.match(r"^(?:\((?P<paren>[^()]+)\)|(?P<bare>[A-Za-z]+))(?:\^2|\*\*2|²)/Hz$", text)
    if not m:
        raise UnitError(f'unknown PSD unit {unit!r}: expected (<unit>)^2/Hz, e.g. "(deg/s)^2/Hz" or "g^2/Hz"')
    dim, factor = parse_unit(m.group("paren") or m.group("bare"))
    return dim, factor * factor


def psd_expected(dim: Dim) -> str:
    units = EXAMPLES.get(dim, ("rad",))
    return f'a PSD of {dimension_name(dim)}, e.g. "({units[0]})^2/Hz"'


def to_si(raw: Any, dim: Dim) -> float:
    """Parse a quantity of dimension ``dim`` into SI. Bare numbers are allowed for time and frequency."""
    if isinstance(raw, bool):
        raise UnitError(f"expected {expected(dim)}; got {raw!r}")
    if isinstance(raw, int | float):
        if dim in (TIME, FREQUENCY):
            return _finite(float(raw), dim)
        raise UnitError(f"missing unit: expected {expected(dim)}; got the bare number {raw!r}")
    if isinstance(raw, dict):
        if set(raw) != {"value", "unit"}:
            raise UnitError(f"a quantity mapping has exactly the keys 'value' and 'unit'; got {sorted(raw)}")
        value, unit = raw["value"], raw["unit"]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise UnitError(f"'value' must be a number; got {value!r}")
        if not isinstance(unit, str):
            raise UnitError(f"'unit' must be a string such as {EXAMPLES.get(dim, ('s',))[0]!r}; got {unit!r}")
        return _convert(float(value), unit, dim)
    if isinstance(raw, str):
        m = _QUANTITY.match(raw)
        if not m:
            raise UnitError(f"expected {expected(dim)}; got {raw!r}")
        value, unit = float(m.group(1)), m.group(2)
        if unit is None:
            if dim in (TIME, FREQUENCY):
                return _finite(value, dim)
            raise UnitError(f"missing unit: expected {expected(dim)}; got {raw!r}")
        return _convert(value, unit, dim)
    raise UnitError(f"expected {expected(dim)}; got {type(raw).__name__} {raw!r}")


def positive(raw: Any, dim: Dim, where: str, example: str = "") -> float:
    """A quantity the user gave at ``where`` (an option with its value, a file's field), in SI and
    > 0; otherwise a UserError naming ``where`` (with ``example`` of a valid value, if given)."""
    from gimbal_ws.common.errors import UserError

    try:
        value = to_si(raw, dim)
    except UnitError as exc:
        raise UserError(f"{where}: {exc}") from None
    if not value > 0:
        hint = f" ({example})" if example else ""
        raise UserError(f"{where}: must be > 0{hint}; got {raw!r}")
    return value


def in_unit(raw: Any, unit: str) -> float:
    """A quantity that must carry its unit (a time or a frequency too: a parameter declared with one,
    gimbal_common.params.param(unit=...)), as a number in ``unit``. Raises UnitError otherwise."""
    dim, factor = parse_unit(unit)
    bare = isinstance(raw, int | float) and not isinstance(raw, bool)
    if isinstance(raw, str):
        m = _QUANTITY.match(raw)
        bare = m is not None and m.group(2) is None
    if bare:
        raise UnitError(f"missing unit: expected {expected(dim)}; got the bare number {raw!r}")
    return to_si(raw, dim) / factor


def _convert(value: float, unit: str, dim: Dim) -> float:
    got, factor = parse_unit(unit)
    if got != dim:
        raise UnitError(f"wrong unit {unit!r} ({dimension_name(got)}): expected {expected(dim)}")
    return _finite(value * factor, dim)


def _finite(value: float, dim: Dim) -> float:
    if not math.isfinite(value):
        raise UnitError(f"expected {dimension_name(dim)} that is finite; got {value!r}")
    return value


def derivative_dim(dim: Dim) -> Dim:
    """The dimension of d/dt of a quantity (a ramp's slope)."""
    return (dim[0], dim[1] - 1)


SAMPLES = "samples"  # a transport delay's unit when counted in samples (to_delay)
DELAY_EXPECTED = 'a delay: a time (s, ms, us) or a number of samples, e.g. "2 ms" or "2 samples"'


def to_delay(raw: Any) -> tuple[float, str]:
    """A transport delay (docs/model.md#transport-delays): (seconds, "s") from a time with its unit, or
    (count, SAMPLES) from ``"<n> samples"`` (or ``sample``); never a bare number (a bare 2 could be
    seconds or samples). Refused below 0 or not finite (UnitError)."""
    value, unit = raw, None
    if isinstance(raw, dict) and set(raw) == {"value", "unit"}:
        value, unit = raw["value"], raw["unit"]
    elif isinstance(raw, str):
        m = _QUANTITY.match(raw)
        if not m:
            raise UnitError(f"expected {DELAY_EXPECTED}; got {raw!r}")
        value, unit = float(m.group(1)), m.group(2)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise UnitError(f"expected {DELAY_EXPECTED}; got {type(raw).__name__} {raw!r}")
    if unit is None:
        raise UnitError(f"missing unit: expected {DELAY_EXPECTED}; got the bare number {raw!r}")
    if not isinstance(unit, str):
        raise UnitError(f"'unit' must be a string such as 'ms' or 'samples'; got {unit!r}")
    if unit.strip() in ("samples", "sample"):
        out = (float(value), SAMPLES)
    else:
        try:
            out = (_convert(float(value), unit, TIME), "s")
        except UnitError:
            raise UnitError(f"wrong unit {unit!r}: expected {DELAY_EXPECTED}") from None
    if not (math.isfinite(out[0]) and out[0] >= 0):
        raise UnitError(f"must be >= 0 (a delay); got {raw!r}")
    return out
