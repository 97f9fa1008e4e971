"""The engine's loop (gimbal_ws.engine.steploop) compiled by numba, ahead of time
(gimbal_ws.engine.aot) and by its
JIT (gimbal_ws.engine.jit), equals it interpreted, bit for bit.

Both run the same kernel functions (gimbal_*.kernels); these cases switch on every branch the loop
has: both loop structures, tracking, split controllers, every gyro and pick-off error source,
friction, current limit, substeps, hard stops, transport delays, base vibration and IMU replay. The
graph-vs-engine tests (test_graph_lockstep.py) then hold the nodes, which call the core classes, to
the loop.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from delays_on import DELAYS_ON
from loop_filters import FILTERS_ON
from noisy_gyro import NOISY_GYRO
from structure_modes import STRUCTURE_ON

from gimbal_ws.engine.run import run_engine
from gimbal_ws.rundata.runconfig import from_scenario
from gimbal_ws.rundata.traces import RunTraces
from gimbal_ws.scenario.loader import load_scenario

pytest.importorskip("numba")

ROOT = Path(__file__).resolve().parents[1]
FIELDS = [f.name for f in dataclasses.fields(RunTraces) if f.name != "metadata"]

STOPS = {  # travel a tracking run passes: both joints meet their stops
    "limits.azimuth.travel": 0.3,
    "limits.elevation.travel": 0.2,
    "limits.elevation.stop_stiffness": 600.0,
}
CASES = {
    "test2_a2 cascade": ("test2_a2", "cascade", {}, {}, {}),
    "test2_a2 traditional": ("test2_a2", "traditional", {}, {}, {}),
    "tracking cascade": ("tracking_a1", "cascade", {}, {}, {}),
    "tracking traditional": ("tracking_a2", "traditional", {}, {}, {}),
    "vibration, noisy sensors, relative pick-off": (
        "vibration_2hz",
        "cascade",
        {},
        NOISY_GYRO,
        {"inner_feedback": "relative", "pickoff_noise_dps": 0.05, "pickoff_quantization_dps": 0.01},
    ),
    "random-walk bias, conditional anti-windup, backward Euler": (
        "test1_S4",
        "cascade",
        {},
        {
            "bias_instability.model": "random_walk",
            "bias_instability.sigma_dps": 0.05,
            "initial_state": "steady",
        },
        {"anti_windup": "conditional", "discretization": "backward_euler"},
    ),
    "friction, current limit, two substeps": (
        "test2_a3",
        "traditional",
        {
            "motor.azimuth.coulomb_friction": 0.02,
            "motor.elevation.viscous_friction": 0.001,
            "motor.elevation.current_limit": 2.0,
            "integrator.substeps": 2,
        },
        {},
        {"anti_windup": "none"},
    ),
    "IMU replay": ("vehicle_replay", "cascade", {}, {}, {}),
    "loop filters, cascade": ("test2_a2", "cascade", {}, {}, FILTERS_ON),
    "loop filters, traditional": ("test2_a2", "traditional", {}, {}, FILTERS_ON),
    "hard stops on both joints": ("tracking_a1", "traditional", STOPS, {}, {}),
    **{
        f"transport delays, {loop}": (
            "test2_a2",
            loop,
            DELAYS_ON["plant"],
            DELAYS_ON["gyro"],
            DELAYS_ON["controller"],
        )
        for loop in ("cascade", "traditional")
    },
    "structural modes, friction, current limit, cascade": (
        "vibration_2hz",
        "cascade",
        {**STRUCTURE_ON, "motor.elevation.coulomb_friction": 0.01, "motor.azimuth.current_limit": 2.0},
        {},
        {"inner_feedback": "relative"},
    ),
    "structural modes, traditional": ("test2_a2", "traditional", STRUCTURE_ON, {}, {}),
}


def _config(scenario: str, loop: str, plant: dict, gyro: dict, controller: dict, duration: float = 1.5):
    cfg = from_scenario(load_scenario(ROOT / "scenarios" / f"{scenario}.yaml"), loop)
    cfg.duration = min(cfg.duration, duration)
    cfg.plant = {**cfg.plant, **plant}
    cfg.gyro = {**cfg.gyro, **gyro}
    cfg.controller = {**cfg.controller, **controller}
    return cfg


@pytest.fixture(params=["aot", "jit"])
def backend(request, monkeypatch):
    """Each compiled loop in turn: the ahead-of-time module (built here if it is not: make setup
    builds it), with numba's JIT made unreachable (no argument may slip past it to the JIT), or
    numba's JIT alone."""
    from gimbal_ws.common.memo import Memo
    from gimbal_ws.engine import aot, jit
    from gimbal_ws.engine import run as engine

    for name in ("_LOOP", "_COEFFICIENTS", "_LIMIT_COUNTS", "_KIND"):
        monkeypatch.setattr(jit, name, None)
    # Coefficient tables of this backend's own filling: tables another backend filled (engine's
    # memo of recent plants) would leave this one's coefficient kernel uncalled, so neither tested
    # nor, for numba's JIT, compiled into the cache that a fresh process then misses.
    monkeypatch.setattr(engine, "_TABLES", Memo(4))
    if request.param == "aot":
        assert aot.ensure_built(quiet=True) is not None, "the ahead-of-time loop could not be built"

        def no_jit():
            raise AssertionError("the ahead-of-time loop handed its arguments to numba's JIT")

        monkeypatch.setattr(jit, "numba_loop", no_jit)
    else:
        monkeypatch.setenv(jit.NO_AOT_ENV, "0")
    yield request.param
    assert jit.kind() == request.param


def _assert_identical(a: RunTraces, b: RunTraces) -> None:
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        # bit for bit, NaN where NaN (unused commands)
        assert np.array_equal(x.view(np.int64), y.view(np.int64)), (name, np.nanmax(np.abs(x - y)))


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_loop_equals_interpreted_bit_for_bit(case, backend):
    cfg = _config(*CASES[case])
    compiled = run_engine(cfg, compiled=True)
    interpreted = run_engine(cfg, compiled=False)
    assert np.isfinite(compiled.los_rate).all()
    _assert_identical(compiled, interpreted)


def test_split_controllers_compiled_equals_interpreted(backend):
    cfg = _config("test2_a2", "cascade", {}, {}, {})
    cfg.split_controllers = True
    _assert_identical(run_engine(cfg, compiled=True), run_engine(cfg, compiled=False))


def test_the_case_list_exercises_what_it_claims(backend):
    """Guard against cases that silently stop testing their branch (e.g. a gyro that never saturates)."""
    cfg = _config(*CASES["vibration, noisy sensors, relative pick-off"])
    tr = run_engine(cfg, compiled=True)
    limit = np.deg2rad(NOISY_GYRO["input_range_dps"])
    assert np.isclose(np.abs(tr.gyro), limit).any()
    assert len(np.unique(tr.gyro[:, 1])) > 100  # noisy, not stuck at the limit
    cfg = _config(*CASES["friction, current limit, two substeps"])
    assert run_engine(cfg, compiled=True).voltage.std() > 0
    cfg = _config("tracking_a1", "cascade", {}, {}, {})
    assert np.isfinite(run_engine(cfg, compiled=True).cmd_los_angle).all()
    for loop in ("cascade", "traditional"):  # the filters and the delays change the voltages
        plain = run_engine(_config("test2_a2", loop, {}, {}, {}), compiled=True).voltage
        for case in (f"loop filters, {loop}", f"transport delays, {loop}"):
            changed = run_engine(_config(*CASES[case]), compiled=True).voltage
            assert np.abs(changed - plain).max() > 0.01, case
    tr = run_engine(_config(*CASES["hard stops on both joints"]), compiled=True)
    travel = np.array([STOPS["limits.azimuth.travel"], STOPS["limits.elevation.travel"]])
    assert (np.abs(tr.joint_position) > travel).any(axis=0).all()  # both joints in contact
    tr = run_engine(_config(*CASES["structural modes, traditional"]), compiled=True)
    assert np.abs(tr.motor_position - tr.joint_position).max() > 1e-5  # the shafts twist


def test_recordings_of_both_loops_are_identical(tmp_path, backend):
    from mcap.reader import make_reader

    cfg = _config("test2_a2", "cascade", {}, {}, {}, duration=0.3)
    bags = []
    for compiled in (True, False):
        out = tmp_path / f"bag_{compiled}"
        run_engine(cfg, record=out, compiled=compiled)
        with open(next(out.glob("*.mcap")), "rb") as f:
            bags.append([(c.topic, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages()])
    assert len(bags[0]) > 300 * 10
    assert bags[0] == bags[1]


@pytest.mark.parametrize("compiled", [True, False])
def test_non_finite_input_raises_the_controllers_error(compiled):
    cfg = _config("test2_a2", "cascade", {}, {}, {})
    cfg.motion = {**cfg.motion, "commands": {**cfg.motion["commands"], "rate_el": None, "rate_az": None}}
    with pytest.raises(ValueError, match=r"^elevation: input cmd is not finite \(nan\)$"):
        run_engine(cfg, compiled=compiled)


def test_jit_compiles_every_function_the_loop_reaches():
    """Every function run_steps calls, directly or through other kernels, lives in a module that
    gimbal_ws.engine.loop_kernels registers and both builds hash into their keys (a kernel elsewhere would
    fail to compile, or run stale after an edit)."""
    import inspect

    from gimbal_ws.engine import loop_kernels, steploop

    modules = {m.__name__ for m in loop_kernels.kernel_modules()}
    seen, todo = set(), [steploop.run_steps]
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        assert f.__module__ in modules, f"{f.__module__}.{f.__name__} is not in loop_kernels.kernel_modules()"
        for name in f.__code__.co_names:
            g = f.__globals__.get(name)
            if inspect.isfunction(g):
                todo.append(g)
    assert len(seen) > 20  # the walk did reach the kernels


_FRESH_PROCESS = """
import sys
import numpy as np
from pathlib import Path
from gimbal_ws.engine import jit
from gimbal_ws.engine.run import run_engine
from gimbal_ws.analysis.metrics import compute_metrics
from gimbal_ws.rundata.runconfig import from_scenario
from gimbal_ws.scenario.loader import load_scenario
cfg = from_scenario(load_scenario(Path(sys.argv[1])), "cascade")
cfg.duration = 1.5
compiled = run_engine(cfg, compiled=True)
metrics = compute_metrics(compiled)  # the limit counts, compiled
unused = sorted(m for m in ("scipy", "numba.np.arraymath", "numba.np.linalg", "rclpy") if m in sys.modules)
interpreted = run_engine(cfg, compiled=False)
same = all(
    np.array_equal(a.view(np.int64), getattr(interpreted, k).view(np.int64))
    for k, a in compiled.arrays().items()
)
print(unused, same, metrics == compute_metrics(interpreted), jit.kind(), "numba" in sys.modules)
"""


def test_a_fresh_process_loads_the_compiled_loop_alone(tmp_path, backend):
    """A fresh process loads the ahead-of-time module without importing numba at all, or (numba's
    JIT) finds the loop in numba's cache (warmed here) and loads it without setting up numba's
    target (gimbal_ws.engine.numbastart: no scipy, none of numba's lowerings); the loaded code computes the
    interpreted traces bit for bit, coefficient fills and the metrics' limit counts included."""
    import os
    import subprocess
    import sys

    from gimbal_ws.analysis.metrics import compute_metrics

    scenario = ROOT / "scenarios" / "test2_a2.yaml"
    compute_metrics(run_engine(_config("test2_a2", "cascade", {}, {}, {}), compiled=True))  # warm cache
    out = subprocess.run(
        [sys.executable, "-c", _FRESH_PROCESS, str(scenario)],
        capture_output=True, text=True, timeout=900, check=True, env=dict(os.environ),
    )  # fmt: skip
    expected = f"[] True True {backend} {backend == 'jit'}"
    assert out.stdout.strip().splitlines()[-1] == expected, out.stdout[-2000:] + out.stderr[-2000:]
    assert "not built ahead of time" not in out.stderr


def test_no_installed_package_extends_numba():
    """gimbal_ws.engine.numbastart skips numba's look-up of extensions: none of the installed distributions
    may register one."""
    from importlib.metadata import entry_points

    assert list(entry_points(group="numba_extensions")) == []


def test_without_the_built_module_numba_runs_the_loop_and_says_so_once(tmp_path, monkeypatch, capsys):
    """Where the ahead-of-time module is not built for these sources (here: an empty cache), the
    engine runs numba's JIT, the same traces, and says once per process how to build it."""
    from gimbal_ws.engine import jit

    for name in ("_LOOP", "_COEFFICIENTS", "_LIMIT_COUNTS", "_KIND", "_SAID_NOT_BUILT"):
        monkeypatch.setattr(jit, name, None if name != "_SAID_NOT_BUILT" else False)
    monkeypatch.setenv("GIMBAL_AOT_CACHE", str(tmp_path))
    cfg = _config("test2_a2", "cascade", {}, {}, {}, duration=0.2)
    first = run_engine(cfg, compiled=True)
    run_engine(cfg, compiled=True)
    assert jit.kind() == "jit"
    assert capsys.readouterr().err.count("not built ahead of time") == 1
    _assert_identical(first, run_engine(cfg, compiled=False))


def _accepted_by_name(spec, args) -> bool:
    """The rule of aot.accepts written out by the dtype's name (the reference its faster form
    keeps: the same arguments refused)."""
    if len(args) != len(spec):
        return False
    for a, (what, n) in zip(args, spec, strict=True):
        if what == "float":
            ok = isinstance(a, float)
        elif what == "tuple":
            ok = type(a) is tuple and len(a) == n and all(isinstance(v, float) for v in a)
        else:
            ok = (
                type(a) is np.ndarray and a.ndim == n and a.dtype.name == what
                and a.flags.c_contiguous and a.flags.writeable and a.flags.aligned
            )  # fmt: skip
        if not ok:
            return False
    return True


class _Sub(np.ndarray):
    """An ndarray subclass (the compiled module takes plain ndarrays only)."""


def _variants(what: str, n: int) -> list:
    """Values for an argument of loop_args' kind (what, n): one it takes and many it may refuse."""
    if what == "float":
        return [0.001, np.float64(0.001), 1, True, "0.001", None]
    if what == "tuple":
        good = tuple(float(k) for k in range(n))
        return [good, good[:-1], list(good), (*good[:-1], 1), (*good[:-1], np.float64(1.0)), np.array(good)]
    shape = (4,) * n
    base = np.zeros(shape, dtype=what)
    frozen = base.copy()
    frozen.setflags(write=False)
    unaligned = np.frombuffer(bytes(1 + base.nbytes), dtype=np.uint8)[1:].view(what).reshape(shape)
    out = [base, frozen, unaligned, np.zeros((4,) * (n + 1), dtype=what), np.zeros(4, dtype=what)[::2]]
    out += [
        np.zeros(shape, dtype=d) for d in ("float64", ">f8", "float32", "int64", "longlong", "int32", "bool")
    ]
    out += [
        np.zeros((8,) * n, dtype=what)[(slice(None, None, 2),) * n],
        base.tolist(),
        base.view(_Sub),
    ]
    return out


def test_aot_accepts_refuses_what_its_rule_by_dtype_name_refuses():
    from gimbal_ws.engine import aot

    spec = aot.loop_args()
    good = tuple(_variants(what, n)[0] for what, n in spec)
    assert aot.accepts(spec, good) and _accepted_by_name(spec, good)
    assert not aot.accepts(spec, good[:-1])
    seen = set()
    for i, (what, n) in enumerate(spec):
        for v in _variants(what, n):
            args = (*good[:i], v, *good[i + 1 :])
            got = aot.accepts(spec, args)
            assert got == _accepted_by_name(spec, args), (i, what, n, v)
            seen.add(got)
    assert seen == {True, False}
