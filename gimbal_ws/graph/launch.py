"""How a node of the graph's table (``gimbal_common.ros.ports.NODES``) is started: its executable
and command line (the runner's and ``gimbal-ws up``'s), its class (the composed runner's), its
default parameter files, and the parameter file the runner writes for it."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from gimbal_common.ros import ports

from gimbal_common import yamltext


def executable(name: str) -> str:
    """The node executable next to this Python (the venv's console scripts), else on PATH."""
    candidate = Path(sys.executable).parent / name
    return str(candidate) if candidate.exists() else name


def ros_args(
    param_files: Iterable[Path], overrides: Sequence[str] = (), node_name: str | None = None
) -> list[str]:
    """``--ros-args``: the node's name (``node_name``: a remap, for an executable), its parameter
    files in order, then single parameters (``name:=value``)."""
    args = ["--ros-args"]
    if node_name is not None:
        args += ["-r", f"__node:={node_name}"]
    for path in param_files:
        args += ["--params-file", str(path)]
    for item in overrides:
        args += ["-p", item]
    return args


def command(node_name: str, param_files: Iterable[Path], overrides: Sequence[str] = ()) -> list[str]:
    """The command line that runs node instance ``node_name`` as a process of its own."""
    exe = executable(ports.spec_of(node_name).executable)
    return [exe, *ros_args(param_files, overrides, node_name=node_name)]


def node_class(node_name: str) -> type:
    """The rclpy node class of ``node_name``'s role (imported)."""
    module, _, name = ports.spec_of(node_name).node_class.partition(":")
    return getattr(importlib.import_module(module), name)


def default_param_files(node_name: str) -> list[Path]:
    """The role's parameter files in its package's share directory (``config/``), model first."""
    from ament_index_python.packages import get_package_share_directory

    spec = ports.spec_of(node_name)
    share = Path(get_package_share_directory(spec.package)) / "config"
    return [share / f for f in spec.param_files]


def write_params(path: Path, node_name: str, params: dict[str, Any]) -> None:
    """A ROS 2 parameter file holding ``params`` for node ``node_name``."""
    path.write_text(yamltext.dump({f"/{node_name}": {"ros__parameters": params}}, sort_keys=True))
