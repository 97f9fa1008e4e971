"""Message type support without the message code generator.

A generated message class imports its C type support on first use through
``rosidl_generator_py.import_type_support``. That package's ``__init__`` also imports its code
generator (``generate_py_impl``: rosidl_parser, lark, the em templates), which a running node never
uses: 0.2-0.25 s of CPU in every node process at its first publisher (bench/: node start-up, five
processes on two cores). ``skip_generator()`` registers the package with its type-support function
only; a process that does generate code imports the generator itself (``generate_py`` is then
missing from the package: ``from rosidl_generator_py.generate_py_impl import generate_py``).
"""

from __future__ import annotations

import importlib.util
import sys

PACKAGE = "rosidl_generator_py"


def skip_generator() -> None:
    """Make ``rosidl_generator_py`` the type-support function alone (idempotent; a no-op when the
    package is already imported or is not laid out as expected)."""
    if PACKAGE in sys.modules:
        return
    spec = importlib.util.find_spec(PACKAGE)
    if spec is None or spec.submodule_search_locations is None:
        return
    package = importlib.util.module_from_spec(spec)  # the package, its __init__ not run
    sys.modules[PACKAGE] = package
    try:
        from rosidl_generator_py.import_type_support_impl import import_type_support
    except ImportError:
        del sys.modules[PACKAGE]
        return
    package.import_type_support = import_type_support
    package.__all__ = ["import_type_support"]
