"""YAML text -> plain data plus a map from field paths to line numbers (from the composed node tree)."""

from __future__ import annotations

from typing import Any

import yaml
from gimbal_common.exceptions import PicklableError

from gimbal_common import yamltext

Path = tuple[str | int, ...]


class YamlSourceError(ValueError, PicklableError):
    def __init__(self, line: int | None, message: str, path: Path = ()) -> None:
        self.line = line
        self.path = path
        self.message = message
        super().__init__(message)


def load_with_lines(text: str) -> tuple[Any, dict[Path, int]]:
    """Parse ``text``; return the data and {path: 1-based line}. Duplicate keys are refused."""
    try:
        node = yamltext.compose(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        problem = exc.problem or exc.context or "parse error"
        raise YamlSourceError(line, f"not valid YAML: {problem}") from None
    except yaml.YAMLError as exc:
        raise YamlSourceError(None, f"not valid YAML: {str(exc).splitlines()[0]}") from None
    if node is None:
        return None, {}
    lines: dict[Path, int] = {(): node.start_mark.line + 1}
    _walk(node, (), lines)
    try:
        data = yamltext.construct(node)
    except yaml.constructor.ConstructorError as exc:
        mark = exc.problem_mark
        raise YamlSourceError(mark.line + 1 if mark else None, f"not valid YAML: {exc.problem}") from None
    return data, lines


def _walk(node: yaml.Node, path: Path, lines: dict[Path, int]) -> None:
    if isinstance(node, yaml.MappingNode):
        seen: dict[Any, int] = {}
        for key_node, value_node in node.value:
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else str(key_node.value)
            line = key_node.start_mark.line + 1
            if key in seen:
                raise YamlSourceError(line, f"duplicate key (first on line {seen[key]})", (*path, key))
            seen[key] = line
            lines[(*path, key)] = line
            _walk(value_node, (*path, key), lines)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            lines[(*path, i)] = item.start_mark.line + 1
            _walk(item, (*path, i), lines)


def line_of(lines: dict[Path, int], path: Path) -> int | None:
    """The line of the longest prefix of ``path`` present in the file."""
    for n in range(len(path), -1, -1):
        key = tuple(path[:n])
        if key in lines:
            return lines[key]
    return None


def format_path(path: Path) -> str:
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "<top level>"
