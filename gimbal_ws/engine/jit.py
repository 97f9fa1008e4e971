"""gimbal_ws.engine.steploop.run_steps compiled with numba, together with every kernel it calls.

Every function of the kernel modules (gimbal_ws.engine.loop_kernels) is registered with numba's
``register_jitable`` (numba then compiles the very Python functions the core classes run), and
``run_steps`` is compiled with ``njit``. The compiled loop is built once per process (``loop()``)
and cached on disk under ``~/.cache/gimbal_ws/numba/<hash>`` (or $GIMBAL_NUMBA_CACHE), the hash
covering numba's version and the source of every kernel module, of gimbal_ws.engine.loop_kernels and of
this file: numba itself checks only the decorated function's own file, so an edited kernel would
otherwise run stale code.
The first run in a fresh environment compiles for several seconds (bench/ measures it).

``loop()`` prefers the same loop compiled ahead of time (gimbal_ws.engine.aot, built by ``make setup``),
which loads without importing numba; numba's JIT (``numba_loop()``) is the fallback where that
module is not built for these sources (said once per process), for arguments it was not built
for, and with GIMBAL_AOT=0.

What keeps the compiled step fast (bench/loop_speed.py measures it against the old loop): the
kernels are separate compiled functions, and an array handed to one is reference-counted (an
atomic increment and decrement per array per call, tens of ns each here). So the plant's and the
gyro's parameters, of fixed size, travel as tuples (by value; a constant index folds), the plant
hands its inertias and eq (15) terms to the substeps as tuples, and ``_entry`` gives run_steps
views of its arrays without an owner (``_unowned``): nothing is counted inside the loop. And the
step's kernels are compiled into their callers (loop_kernels.INLINE), so their arguments are not
marshalled.
"""

from __future__ import annotations

import hashlib
import os
import sys
from collections.abc import Callable
from pathlib import Path

from gimbal_ws.engine import loop_kernels, steploop
from gimbal_ws.engine.loop_kernels import kernel_modules, make_unowned, register_kernels


class Unsupported(Exception):
    """The compiled loop is not available (numba is not importable)."""


def cache_dir() -> Path:
    import numba

    h = hashlib.sha256(numba.__version__.encode())
    for m in kernel_modules():
        h.update(Path(m.__file__).read_bytes())
    h.update(Path(__file__).read_bytes())
    h.update(Path(loop_kernels.__file__).read_bytes())
    root = os.environ.get("GIMBAL_NUMBA_CACHE") or Path.home() / ".cache" / "gimbal_ws" / "numba"
    return Path(root) / h.hexdigest()[:16]


_LOOP: Callable | None = None
_COEFFICIENTS: Callable | None = None
_LIMIT_COUNTS: Callable | None = None
_KIND: str | None = None  # "aot" or "jit": which of them loop() gave
_NUMBA: tuple[Callable, Callable, Callable] | None = None  # numba's (loop, coefficients, limit counts)
_unowned: Callable | None = None  # the intrinsic (loop_kernels.make_unowned), made with the loop
_SAID_NOT_BUILT = False
NO_AOT_ENV = "GIMBAL_AOT"  # "0": numba's JIT even where the ahead-of-time module is built


def loop() -> Callable:
    """The compiled ``steploop.run_steps``: the ahead-of-time module (gimbal_ws.engine.aot) where it is
    built for these sources, which loads without numba; numba's JIT otherwise (compiled, or loaded
    from its cache, on first use), the note that the module is not built said once per process."""
    global _LOOP, _COEFFICIENTS, _LIMIT_COUNTS, _KIND, _SAID_NOT_BUILT
    if _LOOP is not None:
        return _LOOP
    from gimbal_ws.engine import aot

    module = aot.load() if os.environ.get(NO_AOT_ENV) != "0" else None
    if module is not None:
        _COEFFICIENTS, _LIMIT_COUNTS = module.coefficients, module.limit_counts
        _LOOP, _KIND = _checked(module.run_steps), "aot"
        return _LOOP
    if os.environ.get(NO_AOT_ENV) != "0" and not _SAID_NOT_BUILT and aot.numba_version() is not None:
        _SAID_NOT_BUILT = True
        print("gimbal-ws: the engine's loop is not built ahead of time for these sources (make setup,"
              " or python -m gimbal_ws.engine.aot, builds it): numba compiles or loads it instead (~1 s"
              " more per command)", file=sys.stderr)  # fmt: skip
    _LOOP, _COEFFICIENTS, _LIMIT_COUNTS = numba_loop()
    _KIND = "jit"
    return _LOOP


def kind() -> str | None:
    """Which compiled loop this process uses: "aot", "jit", or None (none loaded yet)."""
    return _KIND


def _checked(aot_loop: Callable) -> Callable:
    """``aot_loop`` for the arguments it was built for (gimbal_ws.engine.aot.loop_args); numba's JIT for
    any other layout (a read-only or strided array, another dtype), which specializes on it."""
    from gimbal_ws.engine import aot

    spec = aot.loop_args()

    def for_args(args: tuple) -> Callable:
        """The loop for ``args``, checked once: a run calls it many times (every CHUNK steps and
        every coefficient row it needs) with the same arguments, and the check costs more than
        a call's steps."""
        return aot_loop if aot.accepts(spec, args) else numba_loop()[0]

    def run(k0: int, k1: int, *args):
        return for_args(args)(k0, k1, *args)

    run.for_args = for_args  # type: ignore[attr-defined]
    return run


def numba_loop() -> tuple[Callable, Callable, Callable]:
    """numba's JIT of (``run_steps`` through ``_entry``, ``loop_kernels.coefficients_entry``,
    ``loop_kernels.limit_counts_entry``), compiled or loaded from the cache on first use."""
    global _NUMBA
    if _NUMBA is not None:
        return _NUMBA
    from gimbal_ws.engine import numbastart  # numba without what loading the loop does not use

    try:
        numba = numbastart.import_numba()
    except ImportError as e:  # pragma: no cover - numba is in requirements; a bare install may lack it
        raise Unsupported(f"numba is not importable ({e})") from e
    global _unowned
    _unowned = make_unowned()
    register_kernels()
    cache = True
    try:
        d = cache_dir()
        d.mkdir(parents=True, exist_ok=True)
        numba.config.CACHE_DIR = str(d)
    except OSError:
        cache = False  # no writable cache: compile in every process
    compile_ = numba.njit(cache=cache, nogil=True)
    load = numbastart.cache_only_load if cache else (lambda dispatcher: dispatcher)
    coefficients_ = load(compile_(loop_kernels.coefficients_entry))
    limit_counts_ = load(compile_(loop_kernels.limit_counts_entry))
    _NUMBA = load(compile_(_entry)), coefficients_, limit_counts_
    return _NUMBA


def coefficients() -> Callable:
    """``gimbal_plant.kernels.etd_coefficients`` compiled (with the loop): fills a grid point's
    table row in microseconds where the interpreter takes about a millisecond; the same floats."""
    loop()
    assert _COEFFICIENTS is not None
    return _COEFFICIENTS


_AOT_LIMIT_COUNTS_TRIED = False


def limit_counts() -> Callable | None:
    """``gimbal_plant.kernels.limit_counts`` compiled over float arrays: the loop's if this process
    has built it (an engine run, a study's worker), else the ahead-of-time module's where it is
    built (it loads in about a millisecond, without numba); None otherwise (metrics of a recording
    need not pay for compiling the loop)."""
    global _LIMIT_COUNTS, _AOT_LIMIT_COUNTS_TRIED
    if _LOOP is not None:
        return _LIMIT_COUNTS
    if not _AOT_LIMIT_COUNTS_TRIED and os.environ.get(NO_AOT_ENV) != "0":
        _AOT_LIMIT_COUNTS_TRIED = True
        from gimbal_ws.engine import aot

        module = aot.load()
        if module is not None:
            _LIMIT_COUNTS = module.limit_counts
    return _LIMIT_COUNTS if _AOT_LIMIT_COUNTS_TRIED else None


def _entry(k0, k1, *args):
    """steploop.run_steps over unowned views of its arrays (see _unowned)."""
    return steploop.run_steps(k0, k1, *_unowned(args))
