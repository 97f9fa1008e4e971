"""What every parameter set of the model core shares (plant, gyro, pick-off, controllers): the
error that names the refused field, dotted flat names, and reading a ROS 2 parameter file.

No rclpy: the nodes bridge these flat names to ROS parameters (``gimbal_common.ros.parameters``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml


class ParameterError(ValueError):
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
        doc = yaml.safe_load(text)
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
