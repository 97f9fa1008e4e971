"""Core checks of gimbal_sensors: the shipped parameter file is the default gyro; an ideal gyro
measures a constant rate exactly in steady state."""

from __future__ import annotations

from pathlib import Path

from gimbal_sensors.gyro import RateGyro
from gimbal_sensors.params import GyroParams, load_gyro_params

ROOT = Path(__file__).resolve().parents[1]


def test_config_is_the_default_gyro() -> None:
    assert load_gyro_params(ROOT / "config" / "gyro.yaml") == GyroParams()


def test_constant_rate_in_steady_state() -> None:
    gyro = RateGyro(GyroParams(), 0.001, seed=1)
    rate = (0.0, 0.2, -0.1)
    y = gyro.initial_output(rate)
    for _ in range(5000):
        y = gyro.step(rate)
    assert max(abs(a - b) for a, b in zip(y, rate, strict=True)) < 1e-6
