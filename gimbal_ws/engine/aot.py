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

import hashlib
import importlib.machinery
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

from gimbal_ws.engine import steploop

MODULE = "gimbal_steploop_aot"
BUILD_TIMEOUT_S = 1800.0  # numba compiles the loop (tens of s of CPU), gcc numba's runtime


def numba_version() -> str | None:
    """The installed numba's version, from its distribution's metadata without importing it (None:
    numba is not installed)."""
    spec = importlib.util.find_spec("numba")
    if spec is None or spec.origin is None:
        return None
    site = Path(spec.origin).parent.parent
    found = sorted(site.glob("numba-*.dist-info"))
    if len(found) == 1:
        return found[0].name[len("numba-") : -len(".dist-info")]
    from importlib.metadata import version

    return version("numba")


def key() -> str | None:
    """The build's key (see the module's docstring); None without numba."""
    import numpy

    from gimbal_ws.engine import loop_kernels

    nv = numba_version()
    if nv is None:
        return None
    h = hashlib.sha256()
    for part in (nv, numpy.__version__, sys.version, os.uname().machine, host_cpu(), MODULE):
        h.update(part.encode() + b"\0")
    for m in loop_kernels.kernel_modules():
        h.update(Path(m.__file__).read_bytes())
    h.update(Path(loop_kernels.__file__).read_bytes())
    h.update(Path(__file__).read_bytes())
    return h.hexdigest()[:16]


_CPU_LINES = ("vendor_id", "cpu family", "model\t", "model name", "flags")
_CPU_LINES += ("Features", "CPU implementer", "CPU part")  # ARM's


def host_cpu() -> str:
    """What identifies this machine's CPU and its instruction sets (/proc/cpuinfo's model and flags;
    "" where there is none: the module is then built for the generic CPU of the machine's family)."""
    try:
        text = Path("/proc/cpuinfo").read_text(errors="replace")
    except OSError:
        return ""
    return "\n".join(sorted({line for line in text.splitlines() if line.startswith(_CPU_LINES)}))


def cache_root() -> Path:
    return Path(os.environ.get("GIMBAL_AOT_CACHE") or Path.home() / ".cache" / "gimbal_ws" / "aot")


def module_path() -> Path | None:
    """Where this build's extension module is (or would be); None without numba."""
    k = key()
    if k is None:
        return None
    return cache_root() / k / (MODULE + importlib.machinery.EXTENSION_SUFFIXES[0])


def load() -> ModuleType | None:
    """The built extension module, imported (numba is not); None where it is not built."""
    path = module_path()
    if path is None or not path.is_file():
        return None
    loader = importlib.machinery.ExtensionFileLoader(MODULE, str(path))
    spec = importlib.util.spec_from_file_location(MODULE, path, loader=loader)
    if spec is None:
        return None
    try:
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
    except ImportError:
        return None
    return module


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
            if type(a) is not tuple or len(a) != n or not all(isinstance(v, float) for v in a):
                return False
        elif not (
            type(a) is np.ndarray and a.ndim == n and a.dtype.name == what
            and a.flags.c_contiguous and a.flags.writeable and a.flags.aligned
        ):  # fmt: skip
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


def build(dest: Path) -> None:
    """Compile the module into ``dest`` (a file path), in this process (it imports numba and
    registers the kernels as gimbal_ws.engine.jit does)."""
    import warnings

    from gimbal_ws.engine import loop_kernels, numbastart

    global _unowned
    numba = numbastart.import_numba()
    loop_kernels.register_kernels()
    _unowned = loop_kernels.make_unowned()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", numba.core.errors.NumbaPendingDeprecationWarning)
        from numba.pycc import CC
    cc = CC(MODULE, source_module=sys.modules[__name__])
    if host_cpu():  # this CPU's model and features, as numba's JIT compiles for (keyed: host_cpu)
        from numba.core import codegen

        cc.target_cpu = "host"
        codegen.AOTCPUCodegen._customize_tm_features = codegen.CPUCodegen._get_host_cpu_features  # noqa: SLF001
    cc.output_dir = str(dest.parent)
    cc.output_file = dest.name
    for name, (sig, func) in signatures().items():
        cc.export(name, sig)(func)
    cc.compile()


def ensure_built(quiet: bool = False) -> Path | None:
    """Build the module unless this key's is there (in a child process, into a temporary directory
    moved into place: concurrent builds do not see each other's halves). Returns its path, or None
    where it cannot be built (no numba, no compiler: the reason printed to stderr). Unless ``quiet``,
    says on stderr whether it built the module or reused the one built before, and where."""
    path = module_path()
    if path is None:
        print(
            "gimbal_ws.engine.aot: numba is not installed: the engine's loop runs interpreted",
            file=sys.stderr,
        )
        return None
    if path.is_file():
        if not quiet:
            print(
                f"gimbal_ws.engine.aot: reused the compiled loop {path} (built for these kernels)",
                file=sys.stderr,
            )
        return path
    started = time.monotonic()
    path.parent.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.parent.name}-", dir=path.parent.parent))
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "gimbal_ws.engine.aot", "--build-into", str(tmp / path.name)],
            capture_output=True, text=True, timeout=BUILD_TIMEOUT_S,
        )  # fmt: skip
        if proc.returncode != 0 or not (tmp / path.name).is_file():
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-12:]
            print("gimbal_ws.engine.aot: the ahead-of-time loop could not be built (numba's JIT is used"
                  " instead):\n  " + "\n  ".join(tail), file=sys.stderr)  # fmt: skip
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
        print(f"gimbal_ws.engine.aot: built the compiled loop {path} ({took:.0f} s)", file=sys.stderr)
    return path


def main(argv: list[str] | None = None) -> int:
    import argparse

    p = argparse.ArgumentParser(
        prog="python -m gimbal_ws.engine.aot",
        description="build the engine's loop ahead of time (if not built)",
    )
    p.add_argument("--build-into", type=Path, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.build_into is not None:
        build(a.build_into)
        return 0
    ensure_built()
    return 0  # a failed build is not an error: the engine falls back to numba's JIT


if __name__ == "__main__":
    sys.exit(main())
