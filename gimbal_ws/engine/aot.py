"""gimbal_ws.engine.steploop.run_steps compiled ahead of time (numba.pycc) into an extension module that
loads without numba: the engine's compiled loop in ~1 ms where numba's import and cache load cost
~0.8 s of CPU per command (bench/speed.py --only engine).

The module is built by ``python -m gimbal_ws.engine.aot`` (``make setup``, ``make setup-run`` and
``make setup-test`` run it; a no-op when built) into ``~/.cache/gimbal_ws/aot/<key>`` (or
$GIMBAL_AOT_CACHE), the key covering numba's and numpy's versions, the Python, the machine, and
the source of every kernel module, of gimbal_ws.engine.loop_kernels and of this file: an edited kernel
is a new key,
so a stale module is never loaded (the engine then uses numba's JIT, gimbal_ws.engine.jit, and says so once
per process, until the next build). The build compiles the same functions as the JIT, with the same
kernels compiled into their callers (gimbal_ws.engine.loop_kernels.INLINE) and the same unowned array
views, for
this machine's CPU model and features as the JIT compiles (the key covers /proc/cpuinfo's model and
flags; the generic CPU of the machine's family where there is none); gcc and the Python headers
compile numba's runtime into it. tests/test_engine_compiled.py holds it to the interpreted loop bit for bit.

What the module's functions take is fixed at build time (``loop_args``: C-contiguous, writable
arrays, the plant's and the gyro's parameters as tuples of floats): gimbal_ws.engine.jit checks each call's
arguments (``accepts``) and hands any other layout to numba's JIT.
"""

from __future__ import annotations

import importlib
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from itertools import repeat
from pathlib import Path
from types import ModuleType

from gimbal_common.compiled import KernelBuild

from gimbal_common import compiled
from gimbal_ws.common.process import python_module
from gimbal_ws.engine import steploop

MODULE = "gimbal_steploop_aot"
BUILD_TIMEOUT_S = 1800.0  # numba compiles the loop (tens of s of CPU), gcc numba's runtime


def numba_version() -> str | None:
    """The installed numba's version, from its distribution's metadata without importing it (None:
    numba is not installed)."""
    return compiled.distribution_version("numba")


def key() -> str | None:
    """The build's key (see the module's docstring); None without numba."""
    import numpy

    from gimbal_ws.engine import loop_kernels

    nv = numba_version()
    if nv is None:
        return None
    files = [Path(m.__file__) for m in loop_kernels.kernel_modules()]
    files += [Path(loop_kernels.__file__), Path(__file__)]
    return compiled.source_key(MODULE, nv, numpy.__version__, files)


host_cpu = compiled.host_cpu
cache_root = compiled.cache_root


def module_path() -> Path | None:
    """Where this build's extension module is (or would be); None without numba."""
    k = key()
    return None if k is None else compiled.module_file(MODULE, k)


def load() -> ModuleType | None:
    """The built extension module, imported (numba is not); None where it is not built."""
    path = module_path()
    return None if path is None else compiled.load_extension(MODULE, path)


def node_builds() -> tuple[KernelBuild, ...]:
    """The component packages' kernels as their core classes (and so the nodes) call them
    (gimbal_common.compiled), built with the loop."""
    import gimbal_control.compiled
    import gimbal_plant.compiled
    import gimbal_sensors.compiled

    return gimbal_plant.compiled.BUILD, gimbal_sensors.compiled.BUILD, gimbal_control.compiled.BUILD


def loop_args() -> tuple[tuple[str, int], ...]:
    """What the exported run_steps takes, per argument after (k0, k1): ("float", 0), ("tuple", n)
    (n floats), or (a numpy dtype's name, ndim) of a C-contiguous writable array."""
    import gimbal_plant.kernels as pk
    import gimbal_sensors.kernels as sk

    f1, f2 = ("float64", 1), ("float64", 2)
    return (
        ("float", 0), f2, f2, f2, f2, f2,  # dt, base_w, base_wd, unb, rate_cmd, angle_cmd
        ("tuple", pk.N_PARAMS), f1, f1, f2, ("bool", 1),  # plant_par, x, volt_line, table, have
        ("tuple", sk.N_GYRO_PARAMS), f1, f1, f1, f1, ("int64", 1),  # gyro_par, _st, _line, y, _noise, _ptr
        f2, f2, f2, f2, f2, f2, f2, f1, f1,  # pick_par, _line, _noise, ctl_par, _st, rec, fault, clamp, hold
        ("tuple", 2),  # timeouts
    )  # fmt: skip


# A numpy dtype's name in loop_args as (kind, itemsize): the same dtypes (either byte order), told
# apart by two of the dtype's own fields instead of its name, which numpy builds in Python per call.
_DTYPES = {"float64": ("f", 8), "bool": ("b", 1), "int64": ("i", 8)}


def accepts(spec: tuple[tuple[str, int], ...], args: tuple) -> bool:
    """Whether ``args`` are of ``spec`` (loop_args) exactly: what the module's run_steps was
    compiled for (it converts its arguments to those types without asking)."""
    import numpy as np

    if len(args) != len(spec):
        return False
    for a, (what, n) in zip(args, spec, strict=True):
        if what == "float":
            if not isinstance(a, float):
                return False
        elif what == "tuple":
            if type(a) is not tuple or len(a) != n or not all(map(isinstance, a, repeat(float))):
                return False
        else:
            if type(a) is not np.ndarray or a.ndim != n or (a.dtype.kind, a.dtype.itemsize) != _DTYPES[what]:
                return False
            flags = a.flags
            if not (flags.c_contiguous and flags.writeable and flags.aligned):
                return False
    return True


def signatures():
    """{exported name: (numba signature, the Python function compiled)} of the module."""
    import gimbal_plant.kernels as pk
    from numba.core import types

    from gimbal_ws.engine import loop_kernels

    f8, i8 = types.float64, types.int64
    a1 = types.Array(f8, 1, "C")
    plant_par = types.UniTuple(f8, pk.N_PARAMS)

    def numba_type(what: str, n: int):
        if what == "float":
            return f8
        if what == "tuple":
            return types.UniTuple(f8, n)
        return types.Array({"float64": f8, "int64": i8, "bool": types.boolean}[what], n, "C")

    loop_types = [numba_type(*a) for a in loop_args()]
    return {
        "run_steps": (types.Tuple((i8, i8, i8, f8))(i8, i8, *loop_types), _run_steps_entry),
        "coefficients": (types.none(plant_par, f8, i8, a1), loop_kernels.coefficients_entry),
        "limit_counts": (
            types.UniTuple(i8, 3)(a1, a1, a1, f8, f8, f8, f8, f8),
            loop_kernels.limit_counts_entry,
        ),
    }


_unowned: Callable | None = None  # loop_kernels.make_unowned's intrinsic, made for the build


def _run_steps_entry(
    k0, k1, dt, base_w, base_wd, unb, rate_cmd, angle_cmd, plant_par, x, volt_line, table, have,
    gyro_par, gyro_st, gyro_line, y, gyro_noise, gyro_ptr, pick_par, pick_line, pick_noise, ctl_par,
    ctl_st, rec, fault, clamp, hold, timeouts,
):  # fmt: skip
    """gimbal_ws.engine.jit._entry with its arguments named (an exported function has a fixed signature)."""
    args = (
        dt, base_w, base_wd, unb, rate_cmd, angle_cmd, plant_par, x, volt_line, table, have,
        gyro_par, gyro_st, gyro_line, y, gyro_noise, gyro_ptr, pick_par, pick_line, pick_noise, ctl_par,
        ctl_st, rec, fault, clamp, hold, timeouts,
    )  # fmt: skip
    return steploop.run_steps(k0, k1, *_unowned(args))


def _compile(name: str, dest: Path, exports: dict) -> None:
    """Compile the extension module ``name`` exporting ``exports`` ({name: (numba signature,
    function)}) into ``dest`` (a file path), in this process: numba imported and the kernels
    registered as gimbal_ws.engine.jit does (the same inlining), for this machine's CPU."""
    import warnings

    from gimbal_ws.engine import loop_kernels, numbastart

    numba = numbastart.import_numba()
    loop_kernels.register_kernels()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", numba.core.errors.NumbaPendingDeprecationWarning)
        from numba.pycc import CC
    cc = CC(name, source_module=sys.modules[__name__])
    if host_cpu():  # this CPU's model and features, as numba's JIT compiles for (keyed: host_cpu)
        from numba.core import codegen

        cc.target_cpu = "host"
        codegen.AOTCPUCodegen._customize_tm_features = codegen.CPUCodegen._get_host_cpu_features  # noqa: SLF001
    cc.output_dir = str(dest.parent)
    cc.output_file = dest.name
    for export, (sig, func) in exports.items():
        cc.export(export, sig)(func)
    cc.compile()


def build(dest: Path) -> None:
    """Compile the loop's module into ``dest`` (a file path), in this process."""
    from gimbal_ws.engine import loop_kernels

    global _unowned
    _unowned = loop_kernels.make_unowned()
    _compile(MODULE, dest, signatures())


def build_kernels(build_: KernelBuild, dest: Path) -> None:
    """Compile ``build_``'s module into ``dest`` (a file path), in this process: each export the
    kernel function itself, at its declared signature."""
    exports = {}
    for export, (module, function, sig) in build_.exports.items():
        exports[export] = (sig, getattr(importlib.import_module(module), function))
    _compile(build_.name, dest, exports)


def ensure_built(quiet: bool = False) -> Path | None:
    """Build the loop's module unless this key's is there (``_ensure``). Returns its path, or None
    where it cannot be built (no numba, no compiler: the reason printed to stderr). Unless ``quiet``,
    says on stderr whether it built the module or reused the one built before, and where."""
    path = module_path()
    if path is None:
        print(
            "gimbal_ws.engine.aot: numba is not installed: the engine's loop runs interpreted",
            file=sys.stderr,
        )
        return None
    return _ensure(
        path, [], "the compiled loop", "the ahead-of-time loop (numba's JIT is used instead)", quiet
    )


def ensure_kernels_built(quiet: bool = False) -> dict[str, Path | None]:
    """Build each component package's kernels (``node_builds``) unless built for these sources:
    {module name: its path, or None where it cannot be built (the nodes then run their kernels
    interpreted)}. Says what it did as ensure_built does."""
    out: dict[str, Path | None] = {}
    for b in node_builds():
        path = compiled.module_path(b)
        if path is None:  # no numba: ensure_built has said so
            out[b.name] = None
            continue
        what = f"the compiled kernels {b.name}"
        out[b.name] = _ensure(
            path, ["--kernels", b.name], what, f"{b.name} (its kernels run interpreted)", quiet
        )
    return out


def _ensure(path: Path, args: list[str], what: str, fallback: str, quiet: bool) -> Path | None:
    """The module at ``path``, built unless there (in a child process ``-m gimbal_ws.engine.aot
    --build-into ... args``, into a temporary directory moved into place: concurrent builds do
    not see each other's halves); None where the build failed (``fallback`` says what is used)."""
    if path.is_file():
        if not quiet:
            print(f"gimbal_ws.engine.aot: reused {what} {path} (built for these kernels)", file=sys.stderr)
        return path
    started = time.monotonic()
    path.parent.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.parent.name}-", dir=path.parent.parent))
    try:
        proc = subprocess.run(
            python_module("gimbal_ws.engine.aot", "--build-into", str(tmp / path.name), *args),
            capture_output=True, text=True, timeout=BUILD_TIMEOUT_S,
        )  # fmt: skip
        if proc.returncode != 0 or not (tmp / path.name).is_file():
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-12:]
            print(
                f"gimbal_ws.engine.aot: could not build {fallback}:\n  " + "\n  ".join(tail), file=sys.stderr
            )
            return None
        try:
            tmp.rename(path.parent)
        except OSError:  # another build got there first: its module is the same
            if not path.is_file():
                raise
    except subprocess.TimeoutExpired:
        print(f"gimbal_ws.engine.aot: the build took over {BUILD_TIMEOUT_S:g} s: stopped", file=sys.stderr)
        return None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if not quiet:
        took = time.monotonic() - started
        print(f"gimbal_ws.engine.aot: built {what} {path} ({took:.0f} s)", file=sys.stderr)
    return path


def main(argv: list[str] | None = None) -> int:
    import argparse

    p = argparse.ArgumentParser(
        prog="python -m gimbal_ws.engine.aot",
        description="build the engine's loop and the nodes' kernels ahead of time (if not built)",
    )
    p.add_argument("--build-into", type=Path, help=argparse.SUPPRESS)
    p.add_argument("--kernels", help=argparse.SUPPRESS)  # with --build-into: that KernelBuild
    a = p.parse_args(argv)
    if a.build_into is not None:
        if a.kernels is None:
            build(a.build_into)
        else:
            build_kernels(next(b for b in node_builds() if b.name == a.kernels), a.build_into)
        return 0
    if ensure_built() is not None:
        ensure_kernels_built()
    return 0  # a failed build is not an error: the engine falls back to numba's JIT, the nodes interpret


if __name__ == "__main__":
    sys.exit(main())
