"""Parameter overrides: flat names with their place in the file, checked for names and values
against the core packages' params.

Each section maps to a params class with ``from_flat`` / ``to_flat`` (flat dotted ROS parameter
names). When the class cannot be imported the overrides are only type-checked (scalars or lists of
numbers), so a scenario still loads while a core package is missing or being rebuilt.
"""

from __future__ import annotations

import difflib
import importlib
from collections.abc import Mapping
from typing import Any

from gimbal_common.exceptions import PicklableError

from gimbal_ws.common.memo import flat_defaults, params
from gimbal_ws.scenario import units

SECTIONS: dict[str, tuple[str, str]] = {
    "plant": ("gimbal_plant.params", "PlantParams"),
    "gyro": ("gimbal_sensors.params", "GyroParams"),
    "pickoff": ("gimbal_sensors.params", "PickoffParams"),
    "controller": ("gimbal_control.params", "ControllerParams"),
}

# Set by the scenario's own fields, not by overrides.
RESERVED = {"controller": {"structure": "loop", "mode": "mode"}}

Path = tuple[str | int, ...]


class OverrideError(ValueError, PicklableError):
    def __init__(self, path: Path, message: str) -> None:
        self.path = path
        self.message = message
        super().__init__(message)


def with_paths(section: str, tree: Mapping[str, Any]) -> dict[str, tuple[Any, Path]]:
    """{flat name: (value, path in the file)}; nested mappings become dotted prefixes."""
    out: dict[str, tuple[Any, Path]] = {}

    def walk(node: Mapping[str, Any], prefix: str, path: Path) -> None:
        for key, value in node.items():
            name = f"{prefix}{key}"
            here = (*path, key)
            if isinstance(value, Mapping):
                walk(value, f"{name}.", here)
            else:
                if name in out:
                    raise OverrideError(here, f"'{name}' is given twice")
                out[name] = (value, here)

    walk(tree, "", ("overrides", section))
    return out


def params_class(section: str) -> type | None:
    module_name, class_name = SECTIONS[section]
    try:
        cls = getattr(importlib.import_module(module_name), class_name)
    except (ImportError, AttributeError):
        return None
    return cls if hasattr(cls, "from_flat") and hasattr(cls, "to_flat") else None


def _type_check(name: str, value: Any, path: Path) -> None:
    scalar = (bool, int, float, str)
    if isinstance(value, scalar):
        return
    if isinstance(value, list) and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        return
    raise OverrideError(path, f"expected a number, boolean, string or list of numbers; got {value!r}")


def expand_presets(section: str, flat: dict[str, tuple[Any, Path]]) -> dict[str, tuple[Any, Path]]:
    """The gyro section's ``preset: NAME`` replaced by that grade's fields (gimbal_sensors.grades),
    each at the preset's place in the file; fields given beside the preset win."""
    if section != "gyro":
        return flat
    try:
        from gimbal_sensors import grades
    except ImportError:  # the core package is missing: only the value types are checked
        return flat
    if grades.PRESET_KEY not in flat:
        return flat
    name, path = flat[grades.PRESET_KEY]
    try:
        fields = grades.flat_fields(name)
    except ValueError as exc:
        raise OverrideError(path, getattr(exc, "rule", str(exc))) from None
    rest = {k: v for k, v in flat.items() if k != grades.PRESET_KEY}
    return {**{k: (v, path) for k, v in fields.items()}, **rest}


def quantities(cls: type | None, flat: dict[str, tuple[Any, Path]], resolved: frozenset[str]) -> dict:
    """``flat`` with each parameter declared with a unit (``FlatParams.flat_units``: written with
    its unit, ``80 Hz``) as the number in that unit; names in ``resolved`` already are."""
    units_of = cls.flat_units() if cls is not None and hasattr(cls, "flat_units") else {}
    out = dict(flat)
    for name, (value, path) in flat.items():
        unit = units_of.get(name)
        if unit is not None and name not in resolved:
            try:
                out[name] = (units.in_unit(value, unit), path)
            except units.UnitError as exc:
                raise OverrideError(path, str(exc)) from None
    return out


def check_section(
    section: str, flat: dict[str, tuple[Any, Path]], resolved: frozenset[str] = frozenset()
) -> dict[str, Any]:
    """Validate one section (its presets expanded: ``expand_presets``; its quantities converted:
    ``quantities``, but for the names in ``resolved``); return {flat name: value}."""
    cls = params_class(section)
    flat = quantities(cls, expand_presets(section, flat), resolved)
    values = {name: value for name, (value, _) in flat.items()}
    for name, (value, path) in flat.items():
        _type_check(name, value, path)
        reserved = RESERVED.get(section, {}).get(name)
        if reserved:
            raise OverrideError(path, f"'{name}' is set by the scenario's '{reserved}:' field")
    if cls is None or not flat:
        return values
    try:
        defaults = flat_defaults(cls)
    except Exception:  # a class without usable defaults: names cannot be checked
        return values
    for name, (_, path) in flat.items():
        if name not in defaults:
            close = difflib.get_close_matches(name, list(defaults), n=1, cutoff=0.6)
            hint = f"; did you mean '{close[0]}'?" if close else f" (known: {', '.join(sorted(defaults))})"
            raise OverrideError(path, f"unknown {section} parameter '{name}'{hint}")
    try:
        params(cls, {**defaults, **values}, f"overrides.{section}")
    except ValueError as exc:
        field = getattr(exc, "field", None)
        rule = getattr(exc, "rule", str(exc))
        base_field = field.split("[")[0] if isinstance(field, str) else None
        path = flat[base_field][1] if base_field in flat else ("overrides", section)
        raise OverrideError(path, f"{rule}") from None
    return values
