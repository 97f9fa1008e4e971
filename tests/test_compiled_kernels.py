"""The component packages' kernels compiled ahead of time (gimbal_common.compiled; gimbal_plant,
gimbal_sensors and gimbal_control's ``compiled`` modules, built by `make aot`) give what the same
kernels give interpreted, bit for bit, as the core classes (and so the nodes) call them; they load
without numba; a node whose build is absent says once that its kernels run interpreted."""

from __future__ import annotations

import math
import subprocess
import sys

import gimbal_control.controller as controller_mod
import gimbal_plant.kernels as pk
import gimbal_sensors.gyro as gyro_mod
import gimbal_sensors.kernels as sk
import numpy as np
import pytest
from delays_on import DELAYS_ON
from gimbal_control.controller import GimbalController
from gimbal_control.params import ControllerParams
from gimbal_plant.base import BaseSample
from gimbal_plant.params import PlantParams
from gimbal_plant.plant import GimbalPlant
from gimbal_sensors.gyro import RateGyro
from gimbal_sensors.params import GyroParams
from loop_filters import FILTERS_ON
from noisy_gyro import NOISY_GYRO
from structure_modes import STRUCTURE_ON

from gimbal_common import compiled
from gimbal_control import compiled as control_build
from gimbal_control import kernels as ck
from gimbal_sensors import compiled as sensors_build

pytest.importorskip("numba")

DT = 1e-3
CASES = {  # (plant, gyro, controller) flat settings over the defaults
    "defaults, cascade": ({}, {}, {}),
    "traditional, filters on": ({}, {}, {"structure": "traditional", **FILTERS_ON}),
    "noisy sensors, relative pick-off, conditional anti-windup": (
        {},
        {**NOISY_GYRO, "initial_state": "steady"},
        {
            "inner_feedback": "relative",
            "pickoff_noise_dps": 0.05,
            "pickoff_quantization_dps": 0.01,
            "anti_windup": "conditional",
        },
    ),  # fmt: skip
    "random walk bias, tracking": (
        {},
        {"bias_instability.model": "random_walk", "bias_instability.sigma_dps": 0.05},
        {"mode": "tracking"},
    ),
    "transport delays on every signal": (DELAYS_ON["plant"], DELAYS_ON["gyro"], DELAYS_ON["controller"]),
    "structural modes, friction": ({**STRUCTURE_ON, "motor.elevation.coulomb_friction": 0.01}, {}, {}),
    "friction, current limit, two substeps, stops": (
        {
            "motor.azimuth.coulomb_friction": 0.02,
            "motor.elevation.viscous_friction": 0.001,
            "motor.elevation.current_limit": 2.0,
            "integrator.substeps": 2,
            "limits.azimuth.travel": 0.05,
            "limits.elevation.travel": 0.04,
        },
        {},
        {},
    ),
}


@pytest.fixture(scope="module")
def built():
    """Each package's compiled module (built here if it is not: make setup builds them)."""
    from gimbal_ws.engine import aot

    paths = aot.ensure_kernels_built(quiet=True)
    assert all(paths.values()), f"the nodes' kernels could not be built: {paths}"
    return paths


def _loop(case: str, interpreted: bool, monkeypatch, steps: int = 1500) -> list[tuple[float, ...]]:
    """Every value the core classes compute over ``steps`` closed-loop steps under a moving base."""
    plant_set, gyro_set, ctl_set = CASES[case]
    sensors = sk if interpreted else compiled.load(sensors_build.BUILD)
    control = ck if interpreted else compiled.load(control_build.BUILD)
    assert sensors is not None and control is not None
    monkeypatch.setattr(gyro_mod, "_KERNELS", sensors)
    monkeypatch.setattr(controller_mod, "_KERNELS", control)
    plant = GimbalPlant(PlantParams.from_flat({**PlantParams().to_flat(), **plant_set}))
    if interpreted:
        plant._kernels = pk  # noqa: SLF001 - the interpreted kernels, whatever is built
    assert plant.compiled_kernels is not interpreted
    gyro = RateGyro(GyroParams.from_flat({**GyroParams().to_flat(), **gyro_set}), DT, seed=3)
    ctl = GimbalController(ControllerParams.from_flat({**ControllerParams().to_flat(), **ctl_set}), DT)
    pick = ctl.make_pickoff(seed=5)
    out: list[tuple[float, ...]] = []
    y = None
    for k in range(steps):
        t = k * DT
        base = BaseSample(
            (0.2 * math.sin(3.0 * t), 0.3 * math.sin(5.0 * t), 0.1 * math.cos(2.0 * t)),
            (0.6 * math.cos(3.0 * t), 1.5 * math.cos(5.0 * t), -0.2 * math.sin(2.0 * t)),
            (0.5, -0.2, 9.81),
        )
        o = plant.outputs(base)
        if y is None:
            y = gyro.initial_output(o.omega_A)
        w_bk = ck.outer_axis_rate(o.eps, o.omega_A[0], o.omega_A[2])
        p_az, p_el = pick.measure(o.eta_d, o.eps_d, w_bk, o.omega_A[1])
        v_az, v_el = ctl.step(0.05, -0.03, 0.02, 0.01, y, p_az, p_el, o.los_angle_e, o.los_angle_d)
        flat = [v for field in o for v in (field if isinstance(field, tuple) else (field,))]
        out.append((*flat, *y, p_az, p_el, v_az, v_el, *ctl.kernel_state))
        y = gyro.step(o.omega_A)
        plant.step(v_az, v_el, base, DT, fault=None)
        out.append(tuple(plant.state) + tuple(gyro.state))
    return out


@pytest.mark.parametrize("case", list(CASES))
def test_the_core_classes_compute_the_same_bits_compiled_and_interpreted(case, built, monkeypatch):
    a = np.array(_loop(case, interpreted=False, monkeypatch=monkeypatch), dtype=object)
    b = np.array(_loop(case, interpreted=True, monkeypatch=monkeypatch), dtype=object)
    for i, (x, y) in enumerate(zip(a, b, strict=True)):
        xb, yb = np.array(x, dtype=float).view(np.int64), np.array(y, dtype=float).view(np.int64)
        assert np.array_equal(xb, yb), f"row {i}: {x} != {y}"


def test_the_modules_load_without_numba(built):
    code = (
        "import sys\n"
        "from gimbal_plant import compiled as p\n"
        "from gimbal_sensors import compiled as s\n"
        "from gimbal_control import compiled as c\n"
        "assert p.kernels() and s.kernels() and c.kernels()\n"
        "assert 'numba' not in sys.modules, 'numba was imported'\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr


def test_a_missing_build_runs_interpreted_and_is_said_once(monkeypatch):
    build = compiled.KernelBuild("gimbal_no_such_kernels_aot", ("gimbal_control.kernels",), __name__)
    for memo in ("_LOADED", "_WHY", "_NOTED"):
        monkeypatch.setattr(compiled, memo, type(getattr(compiled, memo))())
    said: list[str] = []
    compiled.note(build, said.append, "the example's kernels")
    compiled.note(build, said.append, "the example's kernels")
    assert compiled.load(build) is None
    assert said == [
        "the example's kernels run interpreted: not built for these sources (make aot builds them)"
    ]
    monkeypatch.setenv(compiled.NO_AOT_ENV, "0")
    monkeypatch.setattr(compiled, "_LOADED", {})
    monkeypatch.setattr(compiled, "_NOTED", set())
    compiled.note(build, said.append, "the example's kernels")
    assert said[-1] == "the example's kernels run interpreted: GIMBAL_AOT=0"


def test_the_key_covers_the_compiled_sources(tmp_path, monkeypatch):
    (tmp_path / "example_kernels.py").write_text("def f(x):\n    return x + 1.0\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    build = compiled.KernelBuild("gimbal_example_aot", ("example_kernels",), __name__)
    before = compiled.key(build)
    (tmp_path / "example_kernels.py").write_text("def f(x):\n    return x + 2.0\n")
    assert compiled.key(build) != before
