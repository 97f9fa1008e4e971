"""Settings: ``KEY=VALUE`` changes to a scenario, the one key -> field mapping of ``run --set``,
``paper --set`` and studies (``vary:``, ``grid:``, ``set:``).

A key is either a scenario field, as a dotted path into the file (``duration``, ``loop``,
``seeds.gyro``, ``base.angular_rate.j``, ``base.angular_rate.j.sinusoid.amplitude``,
``commands.elevation.rate``, ``metrics.settling_band``), or a parameter of a core package:
``plant.<name>``, ``gyro.<name>``, ``pickoff.<name>``, ``controller.<name>`` with the flat ROS
parameter name (``plant.motor.elevation.resistance``), which lands in ``overrides.<section>``. A list
parameter takes one element by index: ``plant.inner.inertia[1]``. Values are YAML scalars in the
file's own syntax (``"20 s"``, ``5 deg/s``, ``1.5``, ``cascade``), so they are validated exactly as
the file is; a mistake names the setting (``--set KEY=VALUE: field: expected ...``).
"""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import yaml

from gimbal_common import yamltext
from gimbal_ws.common.errors import UserError
from gimbal_ws.common.memo import flat_defaults
from gimbal_ws.scenario import overrides as ovr

Path = tuple[str | int, ...]
_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*(\[\d+\])?$")


@dataclass(frozen=True)
class Setting:
    """One change: ``key`` (as written), ``value`` (YAML data), and where it came from for errors:
    ``source`` (a file or ``--set KEY=VALUE``) and ``line`` (None on the command line)."""

    key: str
    value: Any
    source: str
    line: int | None = None


class SettingError(UserError):
    pass


def parse_assignment(text: str) -> Setting:
    """``KEY=VALUE`` from the command line; VALUE is parsed as a YAML scalar (``1.5``, ``"20 s"``)."""
    label = f"--set {text}"
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise SettingError(f'{label}: expected KEY=VALUE, e.g. --set duration="20 s" (docs/scenarios.md)')
    try:
        value = yamltext.load(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        raise SettingError(f"{label}: {key}: not a YAML value: {str(exc).splitlines()[0]}") from None
    if value is None:
        raise SettingError(f"{label}: {key}: a value is needed after '='")
    check_key(key, label)
    return Setting(key, value, label)


def check_key(key: str, source: str, line: int | None = None) -> None:
    if not _KEY.match(key):
        where = f"{source}:{line}" if line else source
        raise SettingError(
            f"{where}: {key}: expected a dotted key (duration, base.angular_rate.j, "
            "plant.motor.elevation.resistance, plant.inner.inertia[1])"
        )


def split_index(key: str) -> tuple[str, int | None]:
    m = re.match(r"^(.*)\[(\d+)\]$", key)
    return (m.group(1), int(m.group(2))) if m else (key, None)


def data_path(key: str) -> Path:
    """Where ``key`` lives in the scenario data: ``('overrides', section, flat name)`` for parameters
    (plus an index for list elements), else the dotted path split."""
    name, index = split_index(key)
    head, _, rest = name.partition(".")
    if head in ovr.SECTIONS and rest:
        return ("overrides", head, rest) if index is None else ("overrides", head, rest, index)
    parts: list[str | int] = list(name.split("."))
    if index is not None:
        parts.append(index)
    return tuple(parts)


def is_parameter(key: str) -> bool:
    return data_path(key)[0] == "overrides"


def parameter_unit(key: str) -> str | None:
    """The unit a parameter ``key`` (``plant.structure.elevation.frequency``) is written with in a
    scenario (its params class's ``flat_units``), None for a plain number or a scenario field."""
    path = data_path(key)
    if path[0] != "overrides" or len(path) != 3:
        return None
    cls = ovr.params_class(str(path[1]))
    return cls.flat_units().get(str(path[2])) if cls is not None and hasattr(cls, "flat_units") else None


def apply(data: Any, settings: list[Setting]) -> tuple[dict[str, Any], dict[Path, Setting]]:
    """A copy of the scenario ``data`` with ``settings`` applied (later ones win), and where each
    changed field came from (data path -> Setting) for error messages."""
    if not isinstance(data, dict):
        return data, {}
    out = copy.deepcopy(data)
    origins: dict[Path, Setting] = {}
    for s in settings:
        path = data_path(s.key)
        if path[0] == "overrides":
            _set_parameter(out, path, s)
        else:
            _set_field(out, path, s)
        origins[path[:3] if path[0] == "overrides" else path] = s
    return out, origins


def _fail(s: Setting, message: str) -> SettingError:
    where = f"{s.source}:{s.line}" if s.line else s.source
    return SettingError(f"{where}: {s.key}: {message}")


def _set_field(data: dict[str, Any], path: Path, s: Setting) -> None:
    node: Any = data
    for i, part in enumerate(path[:-1]):
        nxt = node.get(part) if isinstance(node, dict) else None
        if nxt is None:
            if isinstance(path[i + 1], int):
                raise _fail(s, f"'{part}' is not a list here")
            nxt = node[part] = {}
        elif not isinstance(nxt, dict | list):
            raise _fail(
                s, f"'{'.'.join(map(str, path[: i + 1]))}' is a single value here ({nxt!r}): set it whole"
            )
        node = nxt
    last = path[-1]
    if isinstance(node, list) and (not isinstance(last, int) or last >= len(node)):
        raise _fail(s, f"index {last} is out of range (the list has {len(node)} items)")
    node[last] = s.value


def _set_parameter(data: dict[str, Any], path: Path, s: Setting) -> None:
    section, name = str(path[1]), str(path[2])
    overrides = data.setdefault("overrides", {})
    if not isinstance(overrides, dict):
        return  # the schema refuses it with the file's line
    tree = overrides.setdefault(section, {})
    if not isinstance(tree, dict):
        return
    current = _pop_flat(tree, name)
    value = s.value
    if len(path) == 4:  # one element of a list parameter
        index = int(path[3])
        if current is None:
            current = default_value(section, name)
        if not isinstance(current, list):
            raise _fail(s, f"'{section}.{name}' is not a list parameter: set it without an index")
        if index >= len(current):
            raise _fail(s, f"index {index} is out of range ('{section}.{name}' has {len(current)} items)")
        current = list(current)
        current[index] = value
        value = current
    tree[name] = value


def _pop_flat(tree: dict[str, Any], name: str) -> Any:
    """Remove ``name`` from a section written flat or nested (``motor: {elevation: {R: ..}}``)."""
    if name in tree:
        return tree.pop(name)
    parts = name.split(".")
    for cut in range(1, len(parts)):
        head = ".".join(parts[:cut])
        sub = tree.get(head)
        if isinstance(sub, dict):
            found = _pop_flat(sub, ".".join(parts[cut:]))
            if found is not None:
                if not sub:
                    del tree[head]
                return found
    return None


def default_value(section: str, name: str) -> Any:
    cls = ovr.params_class(section)
    if cls is None:
        return None
    try:
        return flat_defaults(cls).get(name)
    except Exception:  # a class without usable defaults
        return None


def origin_of(origins: Mapping[Path, Setting], loc: Path) -> Setting | None:
    """The setting that wrote the field at ``loc`` (or a field inside it), if any."""
    for n in range(len(loc), 0, -1):
        s = origins.get(tuple(loc[:n]))
        if s is not None:
            return s
    return None
