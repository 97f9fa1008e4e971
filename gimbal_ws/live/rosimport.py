"""Load rclpy's message support without the ROS code generator.

Every generated message module calls ``rosidl_generator_py.import_type_support``; that package's
``__init__`` also imports its code generator (``generate_py_impl``: rosidl_parser, lark, empy,
rosidl_pycommon), which is never used at run time. Measured here: the generator's import was 2.7 s of
the 5.5-7.4 s a ``gimbal-ws param`` call took on the loaded 2-core machine (the rest: numpy, Fast
DDS's participant, discovery), about 0.5 s on a quiet one. ``install()`` registers the package with
only its run-time half (``import_type_support_impl``), so the generator is never imported.
"""

from __future__ import annotations

import importlib.util
import sys
import types


def install() -> None:
    """Register a ``rosidl_generator_py`` that holds only ``import_type_support`` (idempotent; does
    nothing when the real package is already imported or not installed)."""
    if "rosidl_generator_py" in sys.modules:
        return
    spec = importlib.util.find_spec("rosidl_generator_py")
    if spec is None or not spec.submodule_search_locations:
        return
    package = types.ModuleType("rosidl_generator_py")
    package.__path__ = list(spec.submodule_search_locations)
    package.__spec__ = spec
    package.__file__ = spec.origin
    sys.modules["rosidl_generator_py"] = package
    try:
        from rosidl_generator_py.import_type_support_impl import import_type_support
    except ImportError:
        del sys.modules["rosidl_generator_py"]
        return
    package.import_type_support = import_type_support
    package.__all__ = ["import_type_support"]
