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


class _NumpyOnFirstUse(types.ModuleType):
    """Stands in for numpy in ``sys.modules`` until an attribute is asked for, then imports the
    real numpy (which takes its place there) and answers from it, now and on every later access."""

    def __getattr__(self, name: str):
        if isinstance(sys.modules.get("numpy"), _NumpyOnFirstUse):
            del sys.modules["numpy"]
        real = importlib.import_module("numpy")
        return getattr(real, name)


def lazy_numpy() -> None:
    """Make ``import numpy`` cheap until numpy is used (idempotent; nothing when already imported).

    Generated message modules import numpy at their top for their fixed-size array fields
    (geometry_msgs' covariances, service_msgs' ServiceEventInfo that every service type's support
    pulls in), but a by-hand verb never builds such a message: it takes CDR bytes (``raw=True``)
    and decodes them from the definition, and its parameter requests carry no arrays of that
    kind. numpy's import was 0.22 s of CPU (0.8 s wall at load 8 on the 2-core machine) of each
    ``topic echo`` and ``param`` call. (``importlib.util.LazyLoader`` does not help: the import
    statement reads the module's ``__spec__``, which loads it.)"""
    if "numpy" in sys.modules:
        return
    spec = importlib.util.find_spec("numpy")
    if spec is None:
        return
    stub = _NumpyOnFirstUse("numpy")
    stub.__spec__ = spec  # what the import statement reads: no attribute lookup falls through
    stub.__file__ = spec.origin
    sys.modules["numpy"] = stub
