"""Frozen, validated parameter dataclasses that map to flat ROS 2 parameter names.

Shared by gimbal_sensors and gimbal_control. A params
class is a frozen dataclass whose fields are made with :func:`param` (scalar: float, int, bool, str;
``tuple[float, ...]`` shown to ROS as ``list[float]``) or are nested params dataclasses (their names
become dotted prefixes). Construction validates every field; errors are :class:`ParameterError`
naming the field path and the rule. The error type, dotted names and the parameter-file reader are
``gimbal_common.paramfile``'s, shared with the plant's parameters.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import yaml

from gimbal_common.paramfile import ParameterError, flatten, read_ros_params, unflatten

__all__ = ["FlatParams", "ParameterError", "flatten", "nested", "param", "read_ros_params", "to_ros_yaml"]

T = TypeVar("T", bound="FlatParams")


def param(
    default: Any,
    *,
    rule: str | None = None,
    choices: Sequence[str] | None = None,
    length: int | None = None,
    doc: str = "",
) -> Any:
    """A validated field. ``rule``: 'positive', 'nonnegative', 'fraction' (0 <= x < 1) or None;
    ``choices``: allowed strings; ``length``: required list length; ``doc``: unit and source."""
    meta = {"rule": rule, "choices": tuple(choices) if choices else None, "length": length, "doc": doc}
    return dataclasses.field(default=default, metadata=meta)


def nested(factory: Callable[[], Any]) -> Any:
    """A nested params dataclass field; ``factory`` (the class, or a function) makes its default."""
    return dataclasses.field(default_factory=factory, metadata={"nested": True})


def _check_number(name: str, value: Any, want: type, rule: str | None) -> float | int:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(name, f"must be a {want.__name__}, got {type(value).__name__} {value!r}")
    if want is int and not isinstance(value, int):
        raise ParameterError(name, f"must be an int, got {value!r}")
    if not math.isfinite(value):
        raise ParameterError(name, f"must be finite, got {value!r}")
    if rule == "positive" and not value > 0:
        raise ParameterError(name, f"must be > 0, got {value!r}")
    if rule == "nonnegative" and not value >= 0:
        raise ParameterError(name, f"must be >= 0, got {value!r}")
    if rule == "fraction" and not 0 <= value < 1:
        raise ParameterError(name, f"must be in [0, 1), got {value!r}")
    return want(value)


class FlatParams:
    """Mixin for frozen params dataclasses: validation, ``from_flat``/``to_flat``, YAML loading."""

    def __post_init__(self) -> None:
        hints = typing.get_type_hints(type(self))
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if f.metadata.get("nested"):
                if not isinstance(value, hints[f.name]):
                    raise ParameterError(f.name, f"must be a {hints[f.name].__name__} section")
                continue
            object.__setattr__(self, f.name, _coerce(f, hints[f.name], value))

    @classmethod
    def from_flat(cls: type[T], d: Mapping[str, object], source: str = "<dict>") -> T:
        """Build from flat dotted names; missing keys take defaults, unknown keys are refused."""
        remaining = dict(d)
        try:
            obj = cls._from_flat(remaining, "")
        except ParameterError as exc:
            raise exc.within(source=source) from None
        if remaining:
            unknown = ", ".join(sorted(remaining))
            known = ", ".join(cls.flat_names())
            raise ParameterError(unknown, f"unknown parameter (known: {known})", source)
        return obj

    @classmethod
    def _from_flat(cls: type[T], remaining: dict[str, object], prefix: str) -> T:
        kwargs: dict[str, Any] = {}
        for f in dataclasses.fields(cls):  # type: ignore[arg-type]
            name = f"{prefix}{f.name}"
            if f.metadata.get("nested"):
                sub = typing.get_type_hints(cls)[f.name]
                kwargs[f.name] = sub._from_flat(remaining, f"{name}.")
            elif name in remaining:
                kwargs[f.name] = remaining.pop(name)
        try:
            return cls(**kwargs)
        except ParameterError as exc:
            raise exc.within(prefix.rstrip(".")) from None

    def to_flat(self) -> dict[str, float | int | bool | str | list[float]]:
        """Flat dotted names -> ROS 2 parameter values (tuples become lists)."""
        out: dict[str, float | int | bool | str | list[float]] = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if f.metadata.get("nested"):
                out.update({f"{f.name}.{k}": v for k, v in value.to_flat().items()})
            else:
                out[f.name] = list(value) if isinstance(value, tuple) else value
        return out

    @classmethod
    def flat_names(cls) -> list[str]:
        return list(cls().to_flat())  # type: ignore[call-arg]

    @classmethod
    def load(cls: type[T], path: str | Path) -> T:
        """Read a ROS 2 parameter YAML (``<node or /**>: ros__parameters: {nested}``)."""
        return cls.from_flat(read_ros_params(path), source=str(path))


def _coerce(f: dataclasses.Field, hint: Any, value: Any) -> Any:
    rule, choices, length = f.metadata.get("rule"), f.metadata.get("choices"), f.metadata.get("length")
    if hint is bool:
        if not isinstance(value, bool):
            raise ParameterError(f.name, f"must be true or false, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ParameterError(f.name, f"must be a string, got {value!r}")
        if choices and value not in choices:
            raise ParameterError(f.name, f"must be one of {', '.join(choices)}; got {value!r}")
        return value
    if hint in (float, int):
        return _check_number(f.name, value, hint, rule)
    if typing.get_origin(hint) is tuple:
        if isinstance(value, str | bytes) or not isinstance(value, Sequence):
            raise ParameterError(f.name, f"must be a list of numbers, got {value!r}")
        if length is not None and len(value) != length:
            raise ParameterError(f.name, f"must have {length} elements, got {len(value)}")
        return tuple(_check_number(f"{f.name}[{i}]", v, float, rule) for i, v in enumerate(value))
    raise TypeError(f"unsupported parameter type {hint!r} for {f.name}")  # programming error


def to_ros_yaml(params: FlatParams, node: str = "/**") -> str:
    """A ROS 2 parameter YAML text for ``params`` (nested sections for dotted names)."""
    return yaml.safe_dump({node: {"ros__parameters": unflatten(params.to_flat())}}, sort_keys=False)
