"""gimbal_ws.steploop.run_steps compiled with numba, together with every kernel it calls.

Every function of the kernel modules (KERNEL_MODULES) is registered with numba's
``register_jitable`` (numba then compiles the very Python functions the core classes run), and
``run_steps`` is compiled with ``njit``. The compiled loop is built once per process (``loop()``)
and cached on disk under ``~/.cache/gimbal_ws/numba/<hash>`` (or $GIMBAL_NUMBA_CACHE), the hash
covering numba's version and the source of every kernel module and of this file: numba itself
checks only the decorated function's own file, so an edited kernel would otherwise run stale code.
The first run in a fresh environment compiles for several seconds (bench/ measures it).
"""

from __future__ import annotations

import hashlib
import inspect
import os
from collections.abc import Callable
from pathlib import Path
from types import ModuleType


class Unsupported(Exception):
    """The compiled loop is not available (numba is not importable)."""


def kernel_modules() -> tuple[ModuleType, ...]:
    """The modules whose every function is compiled: the components' kernels and the loop."""
    import gimbal_common.faults
    import gimbal_control.kernels
    import gimbal_plant.kernels
    import gimbal_sensors.kernels

    from gimbal_ws import steploop

    # gimbal_common.faults: the F_* layout the kernels read (its Python-only helpers are registered
    # but never called from the loop, so never compiled)
    kernels = gimbal_plant.kernels, gimbal_sensors.kernels, gimbal_control.kernels
    return (*kernels, gimbal_common.faults, steploop)


def cache_dir() -> Path:
    import numba

    h = hashlib.sha256(numba.__version__.encode())
    for m in kernel_modules():
        h.update(Path(m.__file__).read_bytes())
    h.update(Path(__file__).read_bytes())
    root = os.environ.get("GIMBAL_NUMBA_CACHE") or Path.home() / ".cache" / "gimbal_ws" / "numba"
    return Path(root) / h.hexdigest()[:16]


_LOOP: Callable | None = None


def loop() -> Callable:
    """The numba-compiled ``steploop.run_steps`` (compiled, or loaded from the cache, on first use)."""
    global _LOOP
    if _LOOP is not None:
        return _LOOP
    try:
        import numba
        from numba.extending import register_jitable
    except ImportError as e:  # pragma: no cover - numba is in requirements; a bare install may lack it
        raise Unsupported(f"numba is not importable ({e})") from e
    from gimbal_ws import steploop

    for m in kernel_modules():
        for _name, f in inspect.getmembers(m, inspect.isfunction):
            if f.__module__ == m.__name__ and f is not steploop.run_steps:
                register_jitable(f)
    cache = True
    try:
        d = cache_dir()
        d.mkdir(parents=True, exist_ok=True)
        numba.config.CACHE_DIR = str(d)
    except OSError:
        cache = False  # no writable cache: compile in every process
    _LOOP = numba.njit(cache=cache, nogil=True)(steploop.run_steps)
    return _LOOP
