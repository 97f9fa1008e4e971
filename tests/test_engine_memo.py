"""The engine's per-process memos (gimbal_ws.common.memo: parameter objects, sampled signals, coefficient
tables shared by runs of an equal plant, the rows filled ahead along the last run's route)
change no number: a run after others equals a run in a
fresh state, bit for bit, and what is shared cannot be written."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from gimbal_ws.common import memo
from gimbal_ws.common.memo import Memo, freeze
from gimbal_ws.engine import run as engine
from gimbal_ws.rundata.runconfig import from_scenario
from gimbal_ws.rundata.traces import RunTraces
from gimbal_ws.scenario.loader import load_scenario

ROOT = Path(__file__).resolve().parents[1]
FIELDS = [f.name for f in dataclasses.fields(RunTraces) if f.name != "metadata"]


def _clear() -> None:
    for cache in (engine._SAMPLED, engine._TABLES, engine._ROUTES, engine._SUBSTEPS, memo._PARAMS):
        cache.clear()


def _equal(a: RunTraces, b: RunTraces) -> None:
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            assert x.tobytes() == y.tobytes(), name
        else:
            assert x == y, name


@pytest.mark.parametrize("compiled", [True, False])
def test_a_run_after_others_equals_a_fresh_run(compiled: bool) -> None:
    if compiled:
        pytest.importorskip("numba")
    sc = load_scenario(ROOT / "scenarios/test2_a2.yaml", settings=None)
    configs = [from_scenario(sc, loop) for loop in ("traditional", "cascade")]
    configs[0] = dataclasses.replace(configs[0], duration=0.4)
    configs[1] = dataclasses.replace(configs[1], duration=0.4)
    fresh = []
    for c in configs:
        _clear()
        fresh.append(engine.run_engine(c, compiled=compiled))
    _clear()
    for _ in range(2):  # the second pass reuses every memo (tables filled by both loops)
        for c, ref in zip(configs, fresh, strict=True):
            _equal(engine.run_engine(c, compiled=compiled), ref)
    assert len(engine._TABLES._items) == (1 if compiled else 0)


def test_shared_values_are_read_only_and_keys_tell_types_apart() -> None:
    from gimbal_plant.profiles import Step

    ts = engine._times(10, 0.001)
    col = engine._value_column(Step(t0=0.005, before=0.0, after=1.0), ts, 0.001)
    assert col is engine._value_column(Step(t0=0.005, before=0.0, after=1.0), ts, 0.001)
    with pytest.raises(ValueError):
        col[0] = 2.0
    assert freeze({"a": 1}) != freeze({"a": 1.0}) != freeze({"a": True})
    assert freeze({"a": [1.0, 2.0]}) == freeze({"a": [1.0, 2.0]})
    memo = Memo(2)
    for k in range(3):
        memo.get(k, lambda k=k: k * 10)
    assert list(memo._items) == [1, 2] and memo.get(1, lambda: -1) == 10


def test_parameter_objects_built_from_the_last_equal_those_built_whole() -> None:
    """memo.params builds a dict of the last one's names from the last object (its changed
    sections only): the same objects as from_flat, and the same refusals, a value of another type
    (1.0 for an int) counting as a change."""
    from gimbal_plant.params import ParameterError, PlantParams

    _clear()
    base = memo.flat_defaults(PlantParams)
    runs = [
        {"inner.cg_offset": 0.0007},
        {"inner.cg_offset": 0.0008, "motor.elevation.resistance": 4.6},
        {"inner.cg_offset": 0.0008, "motor.elevation.resistance": -4.6},  # refused
        {"integrator.substeps": 2},
        {"integrator.substeps": 2.0},  # refused: 2.0 == 2, but a count is an int
        {"motor.elevation.rotor_inertia": 0.01},  # refused by the plant's own rule (triangle)
        {"inner.cg_offset": 0.0009},
    ]
    for changes in runs:
        flat = {**base, **changes}
        try:
            whole = PlantParams.from_flat(dict(flat), source="s")
        except ParameterError as exc:
            with pytest.raises(ParameterError) as info:
                memo.params(PlantParams, flat, "s")
            assert str(info.value) == str(exc)
            continue
        assert memo.params(PlantParams, flat, "s") == whole


def test_rows_filled_ahead_along_the_last_route_change_no_number(monkeypatch) -> None:
    """A run of another plant (its rows filled before the loop along the route the first run
    passed) equals that run in a fresh state, its loop stopping for few rows (a fresh run's stops
    once for each), and the rows a fresh run fills are on its route."""
    pytest.importorskip("numba")
    from gimbal_ws.engine import jit

    loop = jit.loop()
    calls = [0]
    checked = loop.for_args

    def counted(args):
        fn = checked(args)

        def call(*a):
            calls[0] += 1
            return fn(*a)

        return call

    monkeypatch.setattr(loop, "for_args", counted)
    sc = load_scenario(ROOT / "scenarios/test2_a2.yaml", settings=None)
    first = dataclasses.replace(from_scenario(sc, "traditional"), duration=0.4)
    other = dataclasses.replace(first, plant={**first.plant, "inner.cg_offset": 0.9e-3})
    _clear()
    ref = engine.run_engine(other, compiled=True)
    ((_, have),) = engine._TABLES._items.values()
    route = engine._passed(ref.joint_position[:, 1])
    fresh_stops = calls[0]  # once per row it needs, and CHUNK steps a call
    assert fresh_stops > 50 and set(np.flatnonzero(have).tolist()) <= set(route)
    _clear()
    engine.run_engine(first, compiled=True)
    calls[0] = 0
    _equal(engine.run_engine(other, compiled=True), ref)
    assert len(engine._TABLES._items) == 2 and calls[0] < fresh_stops / 4


def test_a_route_through_elevation_zero_wraps() -> None:
    from gimbal_plant import kernels as pk

    step = 2 * np.pi / pk.GRID
    assert engine._passed(np.array([-1.2 * step, 0.3 * step, 2.0 * step])) == (pk.GRID - 1, 0, 1, 2)
    assert engine._passed(np.array([0.1, np.nan])) == ()


def test_a_gyro_packs_the_parameters_of_its_own_object_and_period() -> None:
    """RateGyro keeps the packed parameters of recent parameter objects: each gyro gets those of
    its object and period, equal to packing them afresh."""
    from gimbal_sensors.gyro import RateGyro, pack_params
    from gimbal_sensors.params import GyroParams

    a, b = GyroParams(), GyroParams(natural_frequency=300.0)
    for p, dt in ((a, 1e-3), (b, 1e-3), (a, 5e-4), (a, 1e-3), (GyroParams(), 5e-4)):
        assert RateGyro(p, dt).kernel_params == pack_params(p, dt)
    assert pack_params(a, 1e-3) != pack_params(b, 1e-3) != pack_params(a, 5e-4)
