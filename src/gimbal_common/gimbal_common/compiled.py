"""Kernels compiled ahead of time: where a build is, its key, and loading it without numba.

A package's kernels (gimbal_plant.kernels, gimbal_sensors.kernels, gimbal_control.kernels: plain
functions of floats) are compiled by numba.pycc into an extension module that imports without
numba (``KernelBuild``: the module's name, the modules whose functions it compiles, the functions it
exports and their signatures). ``make aot`` builds every one (gimbal_ws.engine.aot, which builds
the engine's loop the same way); a package's core classes call ``load(build)`` and, where it gives
None, run the very same functions interpreted: the numbers are the same bit for bit
(tests/test_compiled_kernels.py), only the time differs.

The key: numba's and numpy's versions (from their distributions' metadata, neither imported), the
Python, the machine, this CPU's model and instruction sets (the module is compiled for them), the
module's name, the source of every module it compiles, of the module that declares the build and
of this file. An edited kernel is a new key, so a stale module is never loaded. Builds live in
``~/.cache/gimbal_ws/aot/<key>/`` (or $GIMBAL_AOT_CACHE); GIMBAL_AOT=0 loads none.

Plain Python, no numba, numpy or rclpy import: a node on a stock ROS 2 install without numba runs
its kernels interpreted and says so once (``note``).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.machinery
import importlib.util
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType

NO_AOT_ENV = "GIMBAL_AOT"  # "0": nothing compiled ahead of time is loaded


@dataclass(frozen=True)
class KernelBuild:
    """One extension module of kernels: ``name``, the modules whose functions numba compiles into
    it (every function of each; the key covers their sources), ``declared_in`` (the module that
    declares this build: the key covers it), and ``exports``: {exported name: (module, function,
    numba signature)}."""

    name: str
    modules: tuple[str, ...]
    declared_in: str
    exports: dict[str, tuple[str, str, str]] = field(default_factory=dict)


def distribution_version(name: str) -> str | None:
    """An installed distribution's version, from its metadata without importing it (None: not
    installed). Looks beside the module first (one directory listing), then asks importlib.metadata."""
    spec = importlib.util.find_spec(name)
    if spec is None or spec.origin is None:
        return None
    found = sorted(Path(spec.origin).parent.parent.glob(f"{name}-*.dist-info"))
    if len(found) == 1:
        return found[0].name[len(name) + 1 : -len(".dist-info")]
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(name)
    except PackageNotFoundError:
        return None


_CPU_LINES = ("vendor_id", "cpu family", "model\t", "model name", "flags")
_CPU_LINES += ("Features", "CPU implementer", "CPU part")  # ARM's


def host_cpu() -> str:
    """What identifies this machine's CPU and its instruction sets (/proc/cpuinfo's model and flags;
    "" where there is none: a module is then built for the generic CPU of the machine's family)."""
    try:
        text = Path("/proc/cpuinfo").read_text(errors="replace")
    except OSError:
        return ""
    return "\n".join(sorted({line for line in text.splitlines() if line.startswith(_CPU_LINES)}))


def cache_root() -> Path:
    return Path(os.environ.get("GIMBAL_AOT_CACHE") or Path.home() / ".cache" / "gimbal_ws" / "aot")


def source_key(name: str, numba_version: str, numpy_version: str, files: list[Path]) -> str:
    """The key of an extension module ``name`` compiled from ``files`` (see the module's docstring)."""
    h = hashlib.sha256()
    for part in (numba_version, numpy_version, sys.version, os.uname().machine, host_cpu(), name):
        h.update(part.encode() + b"\0")
    for f in files:
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def key(build: KernelBuild) -> str | None:
    """``build``'s key; None without numba (nothing can have been built)."""
    nv = distribution_version("numba")
    if nv is None:
        return None
    names = (*build.modules, build.declared_in, __name__)
    files = [Path(importlib.import_module(m).__file__) for m in names]
    return source_key(build.name, nv, distribution_version("numpy") or "", files)


def module_file(name: str, key_: str) -> Path:
    """Where the extension module ``name`` of key ``key_`` is (or would be)."""
    return cache_root() / key_ / (name + importlib.machinery.EXTENSION_SUFFIXES[0])


def module_path(build: KernelBuild) -> Path | None:
    """Where ``build``'s extension module is (or would be); None without numba."""
    k = key(build)
    return None if k is None else module_file(build.name, k)


def load_extension(name: str, path: Path) -> ModuleType | None:
    """The extension module ``name`` at ``path``, imported (numba is not); None where it is absent."""
    if not path.is_file():
        return None
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    spec = importlib.util.spec_from_file_location(name, path, loader=loader)
    if spec is None:
        return None
    try:
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
    except ImportError:
        return None
    return module


_LOADED: dict[str, ModuleType | None] = {}
_WHY: dict[str, str] = {}  # build name: why it is not loaded


def load(build: KernelBuild) -> ModuleType | None:
    """``build``'s compiled module (once per process); None where it is not built for these sources
    (``why_not`` says why), with GIMBAL_AOT=0, or without numba."""
    if build.name in _LOADED:
        return _LOADED[build.name]
    module = None
    if os.environ.get(NO_AOT_ENV) == "0":
        _WHY[build.name] = f"{NO_AOT_ENV}=0"
    else:
        path = module_path(build)
        if path is None:
            _WHY[build.name] = "numba is not installed, so nothing is compiled"
        else:
            module = load_extension(build.name, path)
            if module is None:
                _WHY[build.name] = "not built for these sources (make aot builds them)"
    _LOADED[build.name] = module
    return module


def why_not(build: KernelBuild) -> str | None:
    """Why ``build``'s module is not loaded (None: it is, or load() was not called)."""
    return _WHY.get(build.name)


_NOTED: set[str] = set()


def note(build: KernelBuild, say: Callable[[str], None], what: str) -> None:
    """Once per process per build: where ``load(build)`` gave nothing, ``say`` that ``what`` runs
    interpreted, and why."""
    if build.name in _NOTED:
        return
    _NOTED.add(build.name)
    if load(build) is None:
        say(f"{what} run interpreted: {why_not(build)}")
