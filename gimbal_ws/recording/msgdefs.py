"""Complete ROS 2 message definitions (``ros2msg``) read from the installed ``.msg`` files.

rosbag2's MCAP storage stores, per schema, the root ``.msg`` text followed by each dependency,
depth first in sorted order, each once, preceded by a line of 80 ``=`` and ``MSG: <pkg/Type>`` as
the type is spelled in the referring file (rosbag2 ``LocalMessageDefinitionSource``,
docs/message_definition_encoding.md). Files are found through the ament index (the venv is the
ament prefix).
"""

from __future__ import annotations

import json
import os
import re
import sys
from functools import cache
from pathlib import Path

SEPARATOR = "=" * 80 + "\n"
PRIMITIVES = frozenset(
    [
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    ]
)
# A field type at the start of a line, as rosbag2 matches it ("foo_msgs/Bar" in "foo_msgs/Bar[] bar").
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_MAX_DEPTH = 50


# Definitions of types this venv has no package for (no wheel): the standard text of ROS 2 Jazzy.
LOCAL_DEFINITIONS = {
    "tf2_msgs/msg/TFMessage": "geometry_msgs/TransformStamped[] transforms\n",
}


class DefinitionNotFound(LookupError):
    """No ``.msg`` file for a type in the ament index."""


def normalize_type(type_name: str) -> str:
    """``pkg/Type`` or ``pkg/msg/Type`` -> ``pkg/msg/Type``."""
    parts = type_name.split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3:
        return type_name
    raise ValueError(f"not a ROS message type name: {type_name!r} (expected pkg/msg/Type)")


@cache
def _share_dir(package: str) -> Path:  # a process's ament index does not change (~20 lookups a run)
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return Path(get_package_share_directory(package))
    except PackageNotFoundError as exc:
        raise DefinitionNotFound(
            f"package {package!r} is not in the ament index (AMENT_PREFIX_PATH="
            f"{os.environ.get('AMENT_PREFIX_PATH', '')!r})"
        ) from exc


def _interface_file(full: str, suffix: str) -> Path:
    """Where the installed interface file of type ``full`` (``pkg/msg/Name``) with ``suffix`` is."""
    pkg, ns, name = full.split("/")
    return _share_dir(pkg) / ns / f"{name}{suffix}"


@cache
def msg_text(type_name: str) -> str:
    """The raw ``.msg`` text of one type."""
    full = normalize_type(type_name)
    try:
        path = _interface_file(full, ".msg")
    except DefinitionNotFound:
        if full in LOCAL_DEFINITIONS:
            return LOCAL_DEFINITIONS[full]
        raise
    if not path.is_file():
        raise DefinitionNotFound(f"no message definition {path} for {type_name}")
    return path.read_text()


def _dependencies(text: str, package: str) -> list[str]:
    deps: set[str] = set()
    for match in _FIELD_TYPE.finditer(text):
        dep = match.group(1)
        if dep in PRIMITIVES:
            continue
        deps.add(dep if "/" in dep else f"{package}/{dep}")
    return sorted(deps)


@cache
def full_definition(type_name: str) -> str:
    """The complete ``ros2msg`` definition of ``type_name`` (root text, then every dependency)."""
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise DefinitionNotFound(f"recursion too deep resolving {type_name}")
        text = msg_text(name)
        out = text
        for dep in _dependencies(text, normalize_type(name).split("/")[0]):
            if dep not in seen:
                seen.add(dep)
                out += "\n" + SEPARATOR + f"MSG: {dep}\n" + append(dep, depth - 1)
        return out

    return append(type_name, _MAX_DEPTH)


@cache
def type_hash(type_name: str) -> str:
    """The RIHS01 type description hash from the installed ``.json`` (empty string if none)."""
    full = normalize_type(type_name)
    try:
        data = json.loads(_interface_file(full, ".json").read_text())
    except (OSError, ValueError, DefinitionNotFound):
        return ""
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == full:
            return str(entry.get("hash_string", ""))
    return ""


@cache
def first_field_is_stamp(type_name: str) -> bool:
    """True when the first field is a ``std_msgs/Header`` or ``builtin_interfaces/Time``.

    Both begin with ``int32 sec, uint32 nanosec``, so in CDR the stamp sits right after the 4-byte
    encapsulation header (``/clock``'s ``clock`` field included).
    """
    pkg = normalize_type(type_name).split("/")[0]
    for raw in msg_text(type_name).splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        ftype, _, rest = line.partition(" ")
        if "=" in rest:  # a constant, not a field
            continue
        ftype = ftype if "/" in ftype else f"{pkg}/{ftype}"
        return ftype in ("std_msgs/Header", "builtin_interfaces/Time")
    return False
