"""The one parameter-declaration system of the model core (plant, gyro, pick-off, controllers):
frozen, validated dataclasses that map to flat ROS 2 parameter names.

A params class is a frozen dataclass deriving from :class:`FlatParams` whose fields are made with

* :func:`param` — a scalar (float, int, bool, str) or ``tuple[float, ...]`` (shown to ROS as
  ``list[float]``) with a rule, choices or a length; or a value type given as a list (``parse`` /
  ``export``, e.g. an inertia tensor as 6 numbers);
* :func:`nested` — a nested params dataclass whose flat names get its dotted prefix (the field's
  name, or ``flat=`` another, e.g. ``motor.azimuth`` for the field ``motor_azimuth``).

Construction validates every field; a refused value raises :class:`ParameterError` naming the
field path (``motor.azimuth.resistance``) and the rule. ``from_flat`` starts from the defaults
(those of each nested field's own factory), so a partial parameter file changes only what it
names; unknown names are refused. ``load`` reads a ROS 2 parameter file (``read_ros_params``).
The nodes declare these flat names as ROS parameters (``gimbal_common.ros.parameters``); scenario
overrides check against the same classes (``gimbal_ws.scenario.overrides``). No rclpy.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import typing
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import yaml

from gimbal_common import yamltext
from gimbal_common.exceptions import PicklableError

__all__ = [
    "FlatParams",
    "ParameterError",
    "check_number",
    "flatten",
    "nested",
    "param",
    "read_ros_params",
    "to_ros_yaml",
    "unflatten",
]

T = TypeVar("T", bound="FlatParams")
RULES = ("positive", "nonnegative", "fraction", "angle", "count")


class ParameterError(ValueError, PicklableError):
    """A refused parameter: ``<source>: <field.path>: <rule>``."""

    def __init__(self, field: str, rule: str, source: str | None = None) -> None:
        self.field = field
        self.rule = rule
        self.source = source
        prefix = f"{source}: " if source else ""
        super().__init__(f"{prefix}{field}: {rule}")

    def within(self, prefix: str = "", source: str | None = None) -> ParameterError:
        """The same error with the field path prefixed and/or the source set."""
        field = f"{prefix}.{self.field}" if prefix else self.field
        return ParameterError(field, self.rule, source or self.source)


# ------------------------------------------------------------------------------ declaration
def param(
    default: Any = dataclasses.MISSING,
    *,
    rule: str | None = None,
    choices: Sequence[str] | None = None,
    length: int | None = None,
    parse: Callable[[str, Any], Any] | None = None,
    export: Callable[[Any], Any] | None = None,
    doc: str = "",
    unit: str | None = None,
) -> Any:
    """A validated field. ``rule``: 'positive' (> 0), 'nonnegative' (>= 0), 'fraction'
    (0 <= x < 1), 'angle' (|x| <= 2 pi rad), 'count' (an integer >= 1) or None; ``choices``:
    allowed strings; ``length``: required list length; ``parse(name, value)`` / ``export(value)``:
    a value type and its ROS form; ``doc``: unit and source; ``unit``: a quantity that a scenario
    writes with its unit (``"80 Hz"``, converted by gimbal_ws.scenario.overrides), the ROS parameter
    being the number in this unit (``flat_units``)."""
    if rule not in (None, *RULES):
        raise ValueError(f"unknown rule {rule!r}")  # programming error
    meta = {
        "rule": rule,
        "choices": tuple(choices) if choices else None,
        "length": length,
        "parse": parse,
        "export": export,
        "doc": doc,
        "unit": unit,
    }
    return dataclasses.field(default=default, metadata=meta)


def nested(factory: Callable[[], Any], flat: str | None = None) -> Any:
    """A nested params dataclass field; ``factory`` (the class, or a function) makes its default;
    ``flat``: its dotted prefix if not the field's name."""
    return dataclasses.field(default_factory=factory, metadata={"nested": True, "flat": flat})


def check_number(name: str, value: Any, want: type = float, rule: str | None = None) -> float | int:
    """``value`` as a ``want`` (float or int) that obeys ``rule``, or a ParameterError."""
    if rule == "count":
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ParameterError(name, f"must be an integer >= 1, got {value!r}")
        return int(value)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(name, f"must be a number, got {type(value).__name__} {value!r}")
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
    if rule == "angle" and abs(value) > 2.0 * math.pi:
        raise ParameterError(
            name, f"is an angle in rad and must lie in [-2 pi, 2 pi], got {value!r} (degrees?)"
        )
    return want(value)


@functools.cache
def _type_hints(cls: type) -> dict[str, Any]:
    """A params class's resolved field types, once per class: ``typing.get_type_hints`` re-evaluates
    the postponed annotations at every call (a third of a study's per-run set-up, cProfile)."""
    return typing.get_type_hints(cls)


@functools.cache
def _default(cls: type[T]) -> T:
    """``cls()``, built (and validated) once per class: the frozen defaults ``from_flat`` starts
    from, shared (a study builds a run's parameters from them, each run)."""
    return cls()


@functools.cache
def _flat_units(cls: type, prefix: str) -> dict[str, str]:
    """``FlatParams.flat_units``, once per class and prefix (a study's run asks for it for each of
    its varied parameters: the walk over the nested fields was a tenth of a run's set-up)."""
    out: dict[str, str] = {}
    hints = _type_hints(cls)
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        name = f"{prefix}{_flat_name(f)}"
        if f.metadata.get("nested"):
            out.update(_flat_units(hints[f.name], f"{name}."))
        elif f.metadata.get("unit"):
            out[name] = f.metadata["unit"]
    return out


@functools.cache
def _section_names(cls: type, prefix: str) -> frozenset[str]:
    """Every flat name of ``cls`` under ``prefix`` (those of its nested sections too), once per
    class and prefix."""
    out: set[str] = set()
    for s in _slots(cls):
        name = f"{prefix}{s.flat}"
        if s.nested:
            out |= _section_names(s.hint, f"{name}.")
        else:
            out.add(name)
    return frozenset(out)


def resolve_type_hints() -> None:
    """Resolve every params class's field types now (``_type_hints``): a fork server does it once
    for the node processes it forks (``gimbal_ws.graph.spawner.warm``)."""
    pending: list[type] = [FlatParams]
    while pending:
        cls = pending.pop()
        pending.extend(cls.__subclasses__())
        if dataclasses.is_dataclass(cls):
            _slots(cls)


def _flat_name(f: dataclasses.Field) -> str:
    return f.metadata.get("flat") or f.name


class _Slot(typing.NamedTuple):
    """A field of a params class as its methods walk it (``_slots``)."""

    field: dataclasses.Field
    name: str  # the attribute
    flat: str  # its flat name (a nested section's prefix), without the enclosing prefix
    nested: bool
    hint: Any  # its resolved type


@functools.cache
def _slots(cls: type) -> tuple[_Slot, ...]:
    """The fields of a params class with their flat names and types, once per class:
    ``dataclasses.fields`` and the metadata look-ups at every construction and ``to_flat`` were
    a tenth of a study run's parameter set-up (cProfile)."""
    hints = _type_hints(cls)
    return tuple(
        _Slot(f, f.name, _flat_name(f), bool(f.metadata.get("nested")), hints[f.name])
        for f in dataclasses.fields(cls)  # type: ignore[arg-type]
    )


class FlatParams:
    """Mixin for frozen params dataclasses: validation, ``from_flat``/``to_flat``, nested form,
    YAML loading."""

    def __post_init__(self) -> None:
        for s in _slots(type(self)):
            value = getattr(self, s.name)
            if s.nested:
                if not isinstance(value, s.hint):
                    raise ParameterError(s.flat, f"must be a {s.hint.__name__} section")
                continue
            object.__setattr__(self, s.name, _coerce(s.field, s.hint, value))

    @classmethod
    def from_flat(cls: type[T], d: Mapping[str, object], source: str = "<dict>") -> T:
        """Build from flat dotted names; missing keys keep their defaults, unknown keys are refused."""
        if not isinstance(d, Mapping):
            raise ParameterError("<root>", "parameters must be a mapping of dotted names to values", source)
        remaining = dict(d)
        try:
            obj = cls._from_flat(remaining, "", _default(cls))
        except ParameterError as exc:
            raise exc.within(source=source) from None
        if remaining:
            unknown = ", ".join(sorted(remaining))
            known = ", ".join(cls.flat_names())
            raise ParameterError(unknown, f"unknown parameter (known: {known})", source)
        return obj

    def with_flat(self: T, changes: Mapping[str, object], source: str = "<dict>") -> T:
        """This object with the flat names in ``changes`` set: ``from_flat`` of this object's flat
        names updated with ``changes``, the same object or the same refusal. Only the sections
        holding a changed name are built again (and validated: their own rules and those of every
        section around them); the others are this object's own, validated when it was built."""
        remaining = dict(changes)
        try:
            obj = type(self)._from_flat(remaining, "", self)
        except ParameterError as exc:
            raise exc.within(source=source) from None
        if remaining:
            unknown = ", ".join(sorted(remaining))
            known = ", ".join(type(self).flat_names())
            raise ParameterError(unknown, f"unknown parameter (known: {known})", source)
        return obj

    @classmethod
    def _from_flat(cls: type[T], remaining: dict[str, object], prefix: str, default: T) -> T:
        """``default`` with the names of ``remaining`` under ``prefix`` taken from it (popped); a
        section none of whose names is there is ``default``'s own (frozen, validated when built):
        building it again from the same values would give an equal object."""
        if remaining.keys().isdisjoint(_section_names(cls, prefix)):
            return default
        kwargs: dict[str, Any] = {}
        for s in _slots(cls):
            name = f"{prefix}{s.flat}"
            if s.nested:
                kwargs[s.name] = s.hint._from_flat(remaining, f"{name}.", getattr(default, s.name))
            else:
                kwargs[s.name] = remaining.pop(name) if name in remaining else getattr(default, s.name)
        try:
            return cls(**kwargs)
        except ParameterError as exc:
            raise exc.within(prefix.rstrip(".")) from None

    def to_flat(self) -> dict[str, float | int | bool | str | list[float]]:
        """Flat dotted names -> ROS 2 parameter values (tuples and value types become lists)."""
        out: dict[str, float | int | bool | str | list[float]] = {}
        for s in _slots(type(self)):
            value = getattr(self, s.name)
            if s.nested:
                out.update({f"{s.flat}.{k}": v for k, v in value.to_flat().items()})
            elif s.field.metadata.get("export") is not None:
                out[s.flat] = s.field.metadata["export"](value)
            else:
                out[s.flat] = list(value) if isinstance(value, tuple) else value
        return out

    @classmethod
    def flat_names(cls) -> list[str]:
        return list(cls().to_flat())  # type: ignore[call-arg]

    @classmethod
    def flat_units(cls, prefix: str = "") -> dict[str, str]:
        """{flat name: unit} of the fields declared with a ``unit`` (param(unit=...))."""
        return dict(_flat_units(cls, prefix))

    def to_dict(self) -> dict[str, Any]:
        """The nested form of the flat names (``{"motor": {"azimuth": {...}}}``), as in YAML files."""
        return unflatten(self.to_flat())

    @classmethod
    def from_dict(cls: type[T], d: Mapping[str, Any], source: str = "<dict>") -> T:
        return cls.from_flat(flatten(d), source)

    @classmethod
    def load(cls: type[T], path: str | Path) -> T:
        """Read a ROS 2 parameter YAML (``<node or /**>: ros__parameters: {nested}``); an empty
        file is the defaults."""
        return cls.from_flat(read_ros_params(path, empty_ok=True), source=str(path))


def _coerce(f: dataclasses.Field, hint: Any, value: Any) -> Any:
    meta = f.metadata
    rule, choices, length, parse = (
        meta.get("rule"),
        meta.get("choices"),
        meta.get("length"),
        meta.get("parse"),
    )
    name = _flat_name(f)
    if parse is not None:
        return value if isinstance(value, hint) else parse(name, value)
    if hint is bool:
        if not isinstance(value, bool):
            raise ParameterError(name, f"must be true or false, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ParameterError(name, f"must be a string, got {value!r}")
        if choices and value not in choices:
            raise ParameterError(name, f"must be one of {', '.join(choices)}; got {value!r}")
        return value
    if hint in (float, int):
        return check_number(name, value, hint, rule)
    if typing.get_origin(hint) is tuple:
        if isinstance(value, str | bytes) or not isinstance(value, Sequence):
            raise ParameterError(name, f"must be a list of numbers, got {value!r}")
        if length is not None and len(value) != length:
            raise ParameterError(name, f"must have {length} elements, got {len(value)}")
        return tuple(check_number(f"{name}[{i}]", v, float, rule) for i, v in enumerate(value))
    raise TypeError(f"unsupported parameter type {hint!r} for {name}")  # programming error


# ------------------------------------------------------------------------ names and files
def flatten(nested_dict: Mapping[str, Any], prefix: str = "") -> dict[str, object]:
    """``{a: {b: 1}}`` -> ``{"a.b": 1}`` (ROS 2 parameter YAML convention; lists are values)."""
    out: dict[str, object] = {}
    for key, value in nested_dict.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, f"{name}."))
        else:
            out[name] = value
    return out


def unflatten(flat: Mapping[str, object]) -> dict[str, Any]:
    """``{"a.b": 1}`` -> ``{a: {b: 1}}``."""
    out: dict[str, Any] = {}
    for name, value in flat.items():
        branch = out
        *parents, leaf = name.split(".")
        for p in parents:
            branch = branch.setdefault(p, {})
        branch[leaf] = value
    return out


def read_ros_params(path: str | Path, empty_ok: bool = False) -> dict[str, object]:
    """Flat parameters from a ROS 2 parameter file with exactly one ``<node or /**>:`` section
    holding ``ros__parameters``. ``empty_ok``: an empty file gives ``{}`` (all defaults)."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError("<file>", f"cannot read: {exc.strerror or exc}", source) from None
    try:
        doc = yamltext.load(text)
    except yaml.YAMLError as exc:
        raise ParameterError("<file>", f"not valid YAML: {str(exc).splitlines()[0]}", source) from None
    if doc is None and empty_ok:
        return {}
    if not isinstance(doc, Mapping) or len(doc) != 1:
        raise ParameterError("<file>", "must have exactly one '<node or /**>:' section", source)
    ((node, section),) = doc.items()
    if not isinstance(section, Mapping) or not isinstance(section.get("ros__parameters"), Mapping):
        raise ParameterError(str(node), "must contain a 'ros__parameters:' mapping", source)
    extra = set(section) - {"ros__parameters"}
    if extra:
        raise ParameterError(f"{node}.{sorted(extra)[0]}", "unknown key next to ros__parameters", source)
    return flatten(section["ros__parameters"])


def to_ros_yaml(params: FlatParams, node: str = "/**") -> str:
    """A ROS 2 parameter YAML text for ``params`` (nested sections for dotted names)."""
    return yamltext.dump({node: {"ros__parameters": params.to_dict()}}, sort_keys=False)
