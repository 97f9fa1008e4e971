"""Checks of a node's parameter input before it starts: a misspelled parameter, or a params file that
is missing, is not YAML, or has nothing for this node, stops the node with one line (exit 2).

rclpy silently ignores a ``-p name:=value`` or a params-file entry that the node never declares, so
a typo (``-p structur:=traditional``) would run the node on its defaults. ``undeclared`` compares
what the command line and the files gave this node with what it declared (after construction, so
every parameter is declared) and names the closest declared one. ``params_file_problems`` reads
each ``--params-file`` before rclpy does, since rclpy ends a missing or malformed one with a
traceback.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from pathlib import Path

import yaml

from gimbal_common import yamltext

WILDCARDS = ("/**", "**", "/*", "*")


def ros_params_files(argv: Sequence[str]) -> list[str]:
    """The ``--params-file`` arguments inside ``--ros-args ... [--]`` sections of ``argv``."""
    files, in_ros, it = [], False, iter(argv)
    for arg in it:
        if arg == "--ros-args":
            in_ros = True
        elif arg == "--":
            in_ros = False
        elif in_ros and arg == "--params-file":
            files.append(next(it, ""))
    return files


def params_file_problems(argv: Sequence[str], node_names: Sequence[str] = ()) -> list[str]:
    """One line per unusable ``--params-file``: missing, unreadable, not YAML, not a ROS 2 params
    file, or (when ``node_names`` are given) with no entry for any of these nodes or a wildcard."""
    problems = []
    for name in ros_params_files(argv):
        path = Path(name)
        if not name:
            problems.append("--params-file: expected a file name after it")
            continue
        if not path.is_file():
            problems.append(f"--params-file {name}: no such file")
            continue
        try:
            data = yamltext.load(path.read_text())
        except OSError as exc:
            problems.append(f"--params-file {name}: cannot read it: {exc.strerror}")
            continue
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f":{mark.line + 1}" if mark is not None else ""
            what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            problems.append(f"--params-file {name}{where}: not valid YAML: {what}")
            continue
        if not isinstance(data, dict) or not all(
            isinstance(v, dict) and isinstance(v.get("ros__parameters"), dict) for v in data.values()
        ):
            problems.append(
                f"--params-file {name}: expected a ROS 2 parameter file, "
                "'<node name or /**>: {ros__parameters: {name: value, ...}}'"
            )
            continue
        if node_names:
            keys = [str(k) for k in data]
            wanted = [f"/{n.lstrip('/')}" for n in node_names]
            if not any(k in WILDCARDS or k in wanted or f"/{k}" in wanted for k in keys):
                closest = difflib.get_close_matches(keys[0], wanted, n=1) if keys else []
                hint = f"; did you mean {closest[0]}?" if closest else ""
                problems.append(
                    f"--params-file {name}: nothing for node {' or '.join(wanted)} or /** "
                    f"(it holds {', '.join(keys) or 'no node'}){hint}"
                )
    return problems


def undeclared(node) -> list[str]:
    """One line per parameter given to ``node`` (``-p``, params files) that it does not declare."""
    declared = set(node._parameters)  # rclpy's own tables: no public API lists the overrides
    given = set(node._parameter_overrides)
    out = []
    for name in sorted(given - declared):
        closest = difflib.get_close_matches(name, sorted(declared), n=1, cutoff=0.6)
        hint = f"; did you mean {closest[0]}?" if closest else ""
        out.append(f"{node.get_name()}: unknown parameter {name!r}{hint}")
    return out
