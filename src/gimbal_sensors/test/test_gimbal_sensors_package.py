"""The checks a ROS 2 package carries (gimbal_common.package_checks: package.xml well-formed, format 3,
ament_python; every module imports; no file without its docstring), run by `colcon test` (and by
pytest from src/gimbal_sensors)."""

from __future__ import annotations

from pathlib import Path

from gimbal_common.package_checks import check_modules, check_package_xml

PACKAGE = "gimbal_sensors"
ROOT = Path(__file__).resolve().parents[1]


def test_package_xml() -> None:
    check_package_xml(ROOT, PACKAGE)


def test_every_module_imports_and_has_a_docstring() -> None:
    check_modules(ROOT, PACKAGE)
