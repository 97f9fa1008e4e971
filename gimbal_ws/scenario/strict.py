"""Strict pydantic models for the files users write (scenarios, studies), and their mistakes as
``<file>:<line>: <field.path>: <what was expected>`` lines, every mistake of a file at once.

``Strict`` is the base model (unknown keys refused, frozen); ``problems(exc, lines, root)`` turns a
pydantic ``ValidationError`` into (field path, expected) pairs in file order, an unknown key with
its nearest allowed ones ("did you mean"); ``FieldError`` is one such line, carrying the file's
other mistakes (``errors``), and ``raise_all`` raises a list of them as one error. ``read_text``,
``parse_yaml`` and ``validate`` are the steps every such file goes through (read, parse with lines,
version and schema), each mistake one line of the file's error class.
"""

from __future__ import annotations

import difflib
import typing
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn, TypeVar

from gimbal_common.exceptions import PicklableError
from pydantic import BaseModel, ConfigDict, ValidationError

from gimbal_ws.common.errors import UserError
from gimbal_ws.scenario.yamlsrc import YamlSourceError, format_path, line_of, load_with_lines

# Past this many mistakes a file's report ends with "... and N more".
MAX_SHOWN = 20


class Strict(BaseModel):
    model_config = ConfigDict(
        extra="forbid", frozen=True, populate_by_name=True, arbitrary_types_allowed=True, defer_build=True
    )


def integer(v: Any) -> int:
    """A plain integer (a bool or a float is refused, not converted)."""
    if isinstance(v, bool) or not isinstance(v, int):
        raise ValueError(f"expected an integer; got {type(v).__name__} {v!r}")
    return v


class FieldError(UserError, PicklableError):
    """A mistake in a file: ``file``, ``line`` (or None), ``field`` (dotted path), ``expected``;
    ``errors``: every mistake found in the file (this one first), one line each in ``str()``."""

    def __init__(self, file: str, line: int | None, field: str, expected: str) -> None:
        self.file, self.line, self.field, self.expected = file, line, field, expected
        self.errors: list[FieldError] = [self]
        super().__init__(self.one_line)

    @property
    def one_line(self) -> str:
        where = f"{self.file}:{self.line}" if self.line else self.file
        return f"{where}: {self.field}: {self.expected}" if self.field else f"{where}: {self.expected}"

    def __str__(self) -> str:
        shown = [e.one_line for e in self.errors[:MAX_SHOWN]]
        if len(self.errors) > MAX_SHOWN:
            shown.append(f"... and {len(self.errors) - MAX_SHOWN} more (the first {MAX_SHOWN} are shown)")
        return "\n".join(shown)


def raise_all(errors: Sequence[FieldError]) -> NoReturn:
    """Raise the first of ``errors`` carrying them all."""
    first = errors[0]
    first.errors = list(errors)
    raise first


def read_text(path: Path, error: type[FieldError]) -> str:
    """The text of the file at ``path``; a file that cannot be read or is not UTF-8 is an ``error``."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise error(str(path), None, "", f"cannot read: {exc.strerror or exc}") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise error(str(path), None, "", "not a text file (not UTF-8): expected YAML") from None


def parse_yaml(text: str, source: str, error: type[FieldError]) -> tuple[Any, dict]:
    """The YAML data of ``text`` and its {field path: line} map; a YAML mistake is an ``error``."""
    try:
        return load_with_lines(text)
    except YamlSourceError as exc:
        raise error(source, exc.line, format_path(exc.path) if exc.path else "", exc.message) from None


Model = TypeVar("Model", bound=BaseModel)


def validate(
    model: type[Model], data: dict, lines: dict, version: int, fail: Callable[[tuple, str], FieldError]
) -> Model:
    """``data`` (a mapping) as ``model``: a ``version:`` other than ``version`` refused first, then
    every schema mistake at once, each as ``fail(field path, expected)``."""
    if "version" in data and data["version"] != version:
        raise fail(
            ("version",), f"unsupported version {data['version']!r}; this tool reads version {version}"
        )
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise_all([fail(loc, message) for loc, message in problems(exc, lines, model)])


@dataclass(frozen=True)
class LoadedFile:
    """A strict YAML file read, parsed and validated (``load_file``): its model, text, lines and
    ``fail`` (a mistake at a field path, as the file's error)."""

    spec: Any
    text: str
    lines: dict
    fail: Callable[[tuple, str], FieldError]


def load_file(
    path: Path, model: type[Model], version: int, error: type[FieldError], expected: str
) -> LoadedFile:
    """Read, parse and validate the file at ``path`` as ``model`` (each mistake an ``error``; a
    document that is no mapping: ``expected``, what its top level should hold)."""
    src = str(path)
    text = read_text(path, error)
    data, lines = parse_yaml(text, src, error)

    def fail(loc: tuple, message: str) -> FieldError:
        return error(src, line_of(lines, loc), format_path(loc), message)

    if not isinstance(data, dict):
        raise error(src, 1, "", f"expected a mapping: {expected}")
    return LoadedFile(validate(model, data, lines, version, fail), text, lines, fail)


def problems(exc: ValidationError, lines: dict, root: type[BaseModel]) -> list[tuple[tuple, str]]:
    """Every error of ``exc`` as (field path, what was expected), in file order (missing keys
    last). A missing key that an unknown one is the near spelling of ("duraton" for "duration") is
    said once, by the unknown key."""
    errors = sorted(
        exc.errors(),
        # A misspelt required key gives 'unknown' and 'missing': the unknown key says more.
        key=lambda e: (
            e["type"] == "missing",
            line_of(lines, clean_loc(e["loc"], lines)) or 0,
            e["type"] != "extra_forbidden",
        ),
    )
    out: list[tuple[tuple, str]] = []
    meant: set[tuple] = set()
    for err in errors:
        loc = clean_loc(err["loc"], lines)
        if err["type"] == "extra_forbidden":
            close = nearest(str(loc[-1]), allowed_keys(root, loc[:-1]))
            meant.update((*loc[:-1], c) for c in close)
        elif err["type"] == "missing" and loc in meant:
            continue
        out.append((loc, describe(err, loc, root)))
    return out


def nearest(word: str, choices: Sequence[str], n: int = 1) -> list[str]:
    return difflib.get_close_matches(word, list(choices), n=n, cutoff=0.5)


def clean_loc(loc: tuple, lines: dict) -> tuple:
    """Drop pydantic's synthetic parts: the 'constant' of a shorthand profile, union tags."""
    parts = [p for p in loc if not (isinstance(p, str) and ("[" in p or p.startswith("function-")))]
    if parts and parts[-1] == "constant" and tuple(parts) not in lines:
        parts.pop()
    return tuple(parts)


def describe(err: dict[str, Any], loc: tuple, root: type[BaseModel]) -> str:
    """What was expected at ``loc``, in words (an unknown key: the allowed ones, the nearest first)."""
    kind = err["type"]
    got = err.get("input")
    if kind == "missing":
        return "missing (required)"
    if kind == "extra_forbidden":
        allowed = allowed_keys(root, loc[:-1])
        key = loc[-1]
        close = nearest(str(key), allowed)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        return f"unknown key '{key}'{hint} (allowed: {', '.join(allowed)})"
    msg = err["msg"]
    for prefix in ("Value error, ", "Assertion failed, "):
        if msg.startswith(prefix):
            return msg[len(prefix) :]
    if kind == "literal_error":
        return f"expected {msg.removeprefix('Input should be ')}; got {got!r}"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return f"expected a mapping; got {type(got).__name__} {got!r}"
    if kind == "string_pattern_mismatch":
        return f"expected letters, digits, '_', '-' or '.' only; got {got!r}"
    text = msg[0].lower() + msg[1:]
    return f"{text.replace('input should be', 'expected')}; got {got!r}"


def allowed_keys(root: type[BaseModel], loc: tuple) -> list[str]:
    """Field names (aliases) of the model at ``loc`` under ``root``."""
    tp: Any = root
    for part in loc:
        tp = _step(tp, part)
        if tp is None:
            return []
    model = _model_in(tp)
    if model is None or _inside(tp, dict) is not None:
        return []
    return [f.alias or name for name, f in model.model_fields.items() if not name.startswith("scale")]


def _model_in(tp: Any) -> type[BaseModel] | None:
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return tp
    for arg in typing.get_args(tp):
        m = _model_in(arg)
        if m is not None:
            return m
    return None


def _inside(tp: Any, origin: type) -> Any:
    """The ``list[X]`` / ``dict[K, X]`` in ``tp`` (itself, or an arm of a union or an Annotated)."""
    if typing.get_origin(tp) is origin:
        return tp
    for arg in typing.get_args(tp):
        if isinstance(arg, type) and issubclass(arg, BaseModel):
            continue
        found = _inside(arg, origin)
        if found is not None:
            return found
    return None


def _step(tp: Any, part: str | int) -> Any:
    if isinstance(part, int):
        items = _inside(tp, list)
        return typing.get_args(items)[0] if items is not None else None
    mapping = _inside(tp, dict)
    if mapping is not None:
        return typing.get_args(mapping)[1]
    model = _model_in(tp)
    if model is None:
        return None
    for name, f in model.model_fields.items():
        if part in (name, f.alias):
            return f.annotation
    return None
