"""Serialize rclpy messages to exactly the CDR bytes a subscriber receives.

``rclpy.serialization.serialize_message`` returns a buffer of the rmw's *estimated* size, which for
messages with empty sequences is longer than the payload (e.g. 92 instead of 84 bytes for a
two-joint effort-only JointState); DDS sends only the payload. Strict readers (rosbags) reject the
trailing bytes, so the engine's recordings are cut to the exact CDR (XCDR1) size computed here
from the message definition: primitives aligned to their size (at most 8) relative to the end of
the 4-byte encapsulation header; strings and sequences prefixed by a uint32 length.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from functools import cache
from typing import Any

from gimbal_ws.recording import msgdefs

_PRIM_SIZE = {
    "bool": 1, "byte": 1, "char": 1, "int8": 1, "uint8": 1,
    "int16": 2, "uint16": 2, "int32": 4, "uint32": 4, "float32": 4,
    "int64": 8, "uint64": 8, "float64": 8,
}  # fmt: skip
_ARRAY = re.compile(r"^(?P<base>[^\[]+)(?:\[(?P<bound><=)?(?P<n>\d*)\])?$")

SizeFn = Callable[[Any, int], int]


def _align(pos: int, n: int) -> int:
    return (pos + n - 1) & ~(n - 1)


def _string_size(value: Any, pos: int) -> int:
    data = value.encode() if isinstance(value, str) else bytes(value)
    return _align(pos, 4) + 4 + len(data) + 1


def _fields(type_name: str) -> list[tuple[str, str]]:
    pkg = msgdefs.normalize_type(type_name).split("/")[0]
    out = []
    for raw in msgdefs.msg_text(type_name).splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        ftype, name = line.split()[:2]
        if "=" in line.split(None, 1)[1].split()[0] or "=" in name:
            continue  # constant
        base = _ARRAY.match(ftype).group("base")  # type: ignore[union-attr]
        plain = base.split("<=")[0]
        if plain not in _PRIM_SIZE and plain not in ("string", "wstring") and "/" not in base:
            ftype = f"{pkg}/{ftype}" if base != "Header" else f"std_msgs/{ftype}"
        out.append((ftype, name))
    return out


def _element_fn(base: str) -> tuple[SizeFn, int | None]:
    """Size function for one element and its fixed primitive size (None when not primitive)."""
    base = base.split("<=")[0] if base.startswith(("string", "wstring")) else base
    if base in _PRIM_SIZE:
        n = _PRIM_SIZE[base]
        return (lambda _v, pos: _align(pos, n) + n), n
    if base == "string":
        return _string_size, None
    if base == "wstring":
        raise NotImplementedError("wstring fields are not used by the gimbal topics")
    return size_fn(base), None


@cache
def size_fn(type_name: str) -> SizeFn:
    """``fn(msg, pos) -> pos`` after serializing ``msg`` starting at payload offset ``pos``."""
    parts: list[tuple[str, SizeFn]] = []
    for ftype, name in _fields(type_name):
        m = _ARRAY.match(ftype)
        assert m is not None
        base, n, bounded = m.group("base"), m.group("n"), m.group("bound")
        elem, prim = _element_fn(base)
        if "[" not in ftype:
            parts.append((name, elem))
            continue
        fixed = bool(n) and not bounded

        def array_fn(value: Any, pos: int, elem=elem, prim=prim, fixed=fixed) -> int:
            count = len(value)
            if not fixed:
                pos = _align(pos, 4) + 4
            if prim is not None:
                return _align(pos, prim) + prim * count if count else pos
            for item in value:
                pos = elem(item, pos)
            return pos

        parts.append((name, array_fn))

    def fn(msg: Any, pos: int) -> int:
        for name, part in parts:
            pos = part(getattr(msg, name), pos)
        return pos

    if not parts:  # an empty message serializes as one uint8
        return lambda _msg, pos: pos + 1
    return fn


def serialize(msg: Any, type_name: str) -> bytes:
    """The exact CDR payload of an rclpy message (encapsulation header included)."""
    from rclpy.serialization import serialize_message

    raw = serialize_message(msg)
    return raw[: 4 + size_fn(msgdefs.normalize_type(type_name))(msg, 0)]
