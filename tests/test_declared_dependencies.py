"""pyproject.toml and each package.xml declare exactly what the code imports (issue 13).

Imports are read with ``ast`` (every ``import``/``from`` of a module outside the standard library and
the package itself); a Python distribution answers for each module (``packages_distributions``); a
package.xml names ROS packages by their own name and Python ones by their rosdep key.
"""

from __future__ import annotations

import ast
import functools
import sys
import tomllib
import xml.etree.ElementTree as ET
from importlib.metadata import packages_distributions
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
ROS_PACKAGES = ("gimbal_common", "gimbal_plant", "gimbal_sensors", "gimbal_control")
# rosdep keys of the Python modules the nodes import (rosdistro's python.yaml).
ROSDEP_KEYS = {"numpy": "python3-numpy", "yaml": "python3-yaml", "scipy": "python3-scipy"}
# Distributions that provide a ROS package's Python module in this venv (ros-jazzy-* wheels).
ROS_MODULES = {
    "rclpy",
    "builtin_interfaces",
    "rosgraph_msgs",
    "std_msgs",
    "geometry_msgs",
    "sensor_msgs",
    "diagnostic_msgs",
    "rcl_interfaces",
    "ament_index_python",
    "rosidl_generator_py",
}


def imported_modules(root: Path, own: str) -> set[str]:
    found: set[str] = set()
    for path in root.rglob("*.py"):
        if "test" in path.relative_to(root).parts[:1]:
            continue
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                found.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
    return {m for m in found if m not in sys.stdlib_module_names and m != own and m != "__future__"}


@functools.cache
def _distributions() -> dict[str, list[str]]:
    """Module -> distributions (reading every installed distribution's files: seconds in this venv)."""
    return packages_distributions()


def _dist_name(module: str) -> str:
    dists = _distributions().get(module)
    assert dists, f"no installed distribution provides module {module!r}"
    # A ROS module may be listed under its wheel (ros-<pkg>) and a bare alias: the wheel counts.
    names = sorted(d.lower().replace("_", "-") for d in dists)
    return next((n for n in names if n.startswith("ros-")), names[0])


def _declared_name(requirement: str) -> str:
    for sep in "<>=!~;[ ":
        requirement = requirement.split(sep)[0]
    return requirement.lower().replace("_", "-")


def test_pyproject_declares_what_gimbal_ws_imports() -> None:
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    declared = {_declared_name(r) for r in project["dependencies"]}
    imported = {_dist_name(m) for m in imported_modules(REPO / "gimbal_ws", "gimbal_ws")}
    assert declared == imported, (
        f"pyproject.toml dependencies: missing {sorted(imported - declared)}, "
        f"not imported {sorted(declared - imported)}"
    )


@pytest.mark.parametrize("package", ROS_PACKAGES)
def test_package_xml_declares_what_the_package_imports(package: str) -> None:
    root = REPO / "src" / package
    xml = ET.parse(root / "package.xml").getroot()
    declared = {e.text for e in xml if e.tag in ("exec_depend", "depend")}
    expected = set()
    for module in imported_modules(root / package, package):
        if module in ROS_MODULES or module in ROS_PACKAGES:
            expected.add(module)
        else:
            assert module in ROSDEP_KEYS, f"{package} imports {module}: add its rosdep key to this test"
            expected.add(ROSDEP_KEYS[module])
    assert declared == expected, (
        f"{package}/package.xml exec_depend: missing {sorted(expected - declared)}, "
        f"not imported {sorted(declared - expected)}"
    )
