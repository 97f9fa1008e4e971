"""The checks a ROS 2 package carries (package.xml well-formed, format 3, ament_python; every module
imports; no file without its docstring), run by `colcon test` (and by pytest from src/gimbal_sensors)."""

from __future__ import annotations

import ast
import importlib
import xml.etree.ElementTree as ET
from pathlib import Path

PACKAGE = "gimbal_sensors"
ROOT = Path(__file__).resolve().parents[1]


def test_package_xml() -> None:
    xml = ET.parse(ROOT / "package.xml").getroot()
    assert xml.get("format") == "3"
    assert xml.findtext("name") == PACKAGE
    assert xml.findtext("license") and xml.findtext("description") and xml.find("maintainer") is not None
    assert xml.find("export/build_type").text == "ament_python"
    assert (ROOT / "resource" / PACKAGE).is_file()


def test_every_module_imports_and_has_a_docstring() -> None:
    for path in sorted((ROOT / PACKAGE).rglob("*.py")):
        module = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        importlib.import_module(module)
        assert ast.get_docstring(ast.parse(path.read_text())), f"{path} has no module docstring"
