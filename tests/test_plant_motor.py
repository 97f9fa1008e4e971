"""DC motor: eq (17) frequency response at rest, voltage clip, current foldback, friction."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from gimbal_plant.base import BaseSample
from gimbal_plant.motor import applied_voltage, friction_torque, transfer_function
from gimbal_plant.params import MotorParams, PlantParams
from gimbal_plant.plant import GimbalPlant


def _linearize(plant: GimbalPlant) -> tuple[np.ndarray, np.ndarray]:
    """Central-difference Jacobians of the plant's right-hand side at rest (first 6 states)."""
    x0 = np.zeros(8)
    zero = (0.0, 0.0, 0.0)

    def f(x, u):
        return np.array(plant.derivative(tuple(x), u[0], u[1], zero, zero, zero))[:6]

    h = 1e-6
    a = np.zeros((6, 6))
    b = np.zeros((6, 2))
    for j in range(6):
        d = np.zeros(8)
        d[j] = h
        a[:, j] = (f(x0 + d, (0, 0)) - f(x0 - d, (0, 0))) / (2 * h)
    for j in range(2):
        du = np.zeros(2)
        du[j] = 1.0
        b[:, j] = (f(x0, du) - f(x0, -du)) / 2.0
    return a, b


def test_default_plant_at_rest_reproduces_eq17() -> None:
    plant = GimbalPlant(PlantParams())
    a, b = _linearize(plant)
    w = np.logspace(-2, 5, 60)
    for axis in (0, 1):  # input voltage az/el -> output relative rate eta_d / eps_d (states 2, 3)
        for wk in w:
            s = 1j * wk
            g = np.linalg.solve(s * np.eye(6) - a, b[:, axis])[2 + axis]
            g17 = 24637.68 / (s**2 + 1500 * s + 20942)
            assert abs(g - g17) <= 1e-3 * abs(g17), (axis, wk)
        # no cross-coupling at rest with the defaults (A_de = 0)
        other = np.linalg.solve(1j * 10.0 * np.eye(6) - a, b[:, axis])[3 - axis]
        assert abs(other) < 1e-12


def test_transfer_function_coefficients_eq17() -> None:
    num, den = transfer_function(MotorParams(), 0.0115)
    assert num[0] == pytest.approx(24637.68, rel=1e-6)
    assert den[1] == pytest.approx(1500.0, rel=1e-12)
    assert den[2] == pytest.approx(20942.0, rel=1e-4)


def test_voltage_clip_and_current_foldback() -> None:
    m = MotorParams()
    assert applied_voltage(m, 100.0, 0.0, 0.0) == 27.0
    assert applied_voltage(m, -100.0, 0.0, 0.0) == -27.0
    assert applied_voltage(m, 5.0, 0.0, 0.0) == 5.0
    lim = dataclasses.replace(m, current_limit=1.0)
    # at rest: at most R * I_max; moving at 10 rad/s: the back-EMF adds K_e * 10
    assert applied_voltage(lim, 20.0, 0.0, 0.0) == pytest.approx(4.5)
    assert applied_voltage(lim, 20.0, 0.0, 10.0) == pytest.approx(4.5 + 8.5)
    assert applied_voltage(lim, -20.0, 0.0, 10.0) == pytest.approx(-4.5 + 8.5)
    with pytest.raises(ValueError):
        applied_voltage(m, float("nan"), 0.0, 0.0)


def test_current_limit_holds_in_simulation() -> None:
    p = dataclasses.replace(
        PlantParams(), motor_azimuth=dataclasses.replace(MotorParams(), current_limit=1.0)
    )
    plant = GimbalPlant(p)
    peak = 0.0
    for _ in range(300):
        plant.step(27.0, 0.0, BaseSample.still(), 1e-3)
        peak = max(peak, abs(plant.state.i_az))
    assert peak <= 1.0 + 1e-9
    assert peak > 0.9


def test_friction() -> None:
    m = dataclasses.replace(MotorParams(), viscous_friction=0.01, coulomb_friction=0.05)
    assert friction_torque(m, 2.0) == pytest.approx(-0.02 - 0.05, rel=1e-9)
    assert friction_torque(m, -2.0) == pytest.approx(0.02 + 0.05, rel=1e-9)
    assert friction_torque(m, 0.0) == 0.0
    assert friction_torque(MotorParams(), 3.0) == 0.0


def test_viscous_friction_slows_the_free_motor() -> None:
    base = PlantParams()
    fr = dataclasses.replace(base, motor_elevation=dataclasses.replace(MotorParams(), viscous_friction=0.05))
    rates = []
    for p in (base, fr):
        plant = GimbalPlant(p)
        for _ in range(200):
            plant.step(0.0, 10.0, BaseSample.still(), 1e-3)
        rates.append(plant.state.eps_d)
    assert 0 < rates[1] < rates[0]
