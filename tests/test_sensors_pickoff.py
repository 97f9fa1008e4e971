"""Rate pick-off of the cascade inner loop."""

from __future__ import annotations

import math

import pytest
from gimbal_sensors.params import ParameterError, PickoffParams
from gimbal_sensors.pickoff import RatePickoff

DEG = math.pi / 180


def test_sources() -> None:
    assert RatePickoff().measure(1.0, 2.0, 3.0, 4.0) == (3.0, 4.0)  # inertial: (w_Bk, w_Ae)
    assert RatePickoff(PickoffParams(source="relative")).measure(1.0, 2.0, 3.0, 4.0) == (1.0, 2.0)


def test_noise_is_seeded_and_quantization() -> None:
    p = PickoffParams(noise_dps=0.1)
    a = [RatePickoff(p, seed=4).measure(0, 0, 0, 0) for _ in range(1)]
    b = [RatePickoff(p, seed=4).measure(0, 0, 0, 0) for _ in range(1)]
    assert a == b and a[0] != (0.0, 0.0)
    q = RatePickoff(PickoffParams(quantization_dps=1.0))
    az, el = q.measure(0, 0, 1.4 * DEG, -2.6 * DEG)
    assert az == pytest.approx(1.0 * DEG) and el == pytest.approx(-3.0 * DEG)


def test_bad_source() -> None:
    with pytest.raises(ParameterError, match="source: must be one of inertial, relative"):
        PickoffParams.from_flat({"source": "encoder"})
