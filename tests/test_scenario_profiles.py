"""Signal profiles: analytic derivatives against finite differences; base motion and command sampling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gimbal_plant.base import BaseMotion, BaseSample, CommandProfile
from gimbal_plant.profiles import Constant, Ramp, Sinusoid, Step, Sum, Tabulated, signal_from_spec

SIGNALS = [
    Constant(2.5),
    Step(0.3, -1.0, 4.0),
    Ramp(0.2, 3.0, 0.7, 1.0),
    Ramp(0.1, -2.0),
    Sinusoid(0.7, 2.3, 0.4, 0.1),
    Sum((Sinusoid(1.0, 5.0), Ramp(0.0, 0.5), Constant(-3.0))),
    Tabulated([0.0, 0.25, 0.6, 1.0], [0.0, 1.0, -0.5, 2.0]),
]
# Points away from every break (steps, ramp corners, table knots), where the derivative exists.
TIMES = np.array([0.05, 0.13, 0.41, 0.52, 0.83, 0.97, 1.3])


@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: type(s).__name__)
def test_derivative_matches_central_difference(sig) -> None:
    h = 1e-6
    for t in TIMES:
        fd = (sig.value(t + h) - sig.value(t - h)) / (2 * h)
        assert sig.derivative(t) == pytest.approx(fd, rel=1e-6, abs=1e-6)
        assert sig.both(t) == (sig.value(t), sig.derivative(t))


@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: type(s).__name__)
def test_spec_round_trip(sig) -> None:
    again = signal_from_spec(sig.to_spec())
    for t in TIMES:
        assert again.both(t) == sig.both(t)


def test_breaks_are_right_continuous_and_steps_have_zero_derivative() -> None:
    s = Step(0.3, -1.0, 4.0)
    assert s.value(0.3) == 4.0 and s.value(0.2999999) == -1.0 and s.derivative(0.3) == 0.0
    r = Ramp(0.2, 3.0, 0.7, 1.0)
    assert r.both(0.2) == (1.0, 3.0)
    assert r.both(0.7) == pytest.approx((2.5, 0.0))
    assert r.both(5.0) == pytest.approx((2.5, 0.0))
    tab = Tabulated([0.0, 1.0], [0.0, 2.0])
    assert tab.both(-1.0) == (0.0, 0.0) and tab.both(3.0) == (2.0, 0.0) and tab.both(0.5) == (1.0, 2.0)


def test_bad_tables_and_ramps_refused() -> None:
    with pytest.raises(ValueError, match="increase"):
        Tabulated([0.0, 0.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="values"):
        Tabulated([0.0, 1.0], [1.0])
    with pytest.raises(ValueError, match="before its start"):
        Ramp(1.0, 1.0, 0.5)


def test_base_motion_sample_uses_analytic_derivative() -> None:
    m = BaseMotion([Sinusoid(0.1, 2.0), None, Ramp(0.0, 0.3)], [Constant(9.8), None, Step(0.5, 0.0, 1.0)])
    s = m.sample(0.25)
    w = 2 * math.pi * 2.0
    assert isinstance(s, BaseSample)
    assert s.omega == pytest.approx((0.1 * math.sin(w * 0.25), 0.0, 0.075))
    assert s.omega_dot == pytest.approx((0.1 * w * math.cos(w * 0.25), 0.0, 0.3))
    assert s.linear_accel == (9.8, 0.0, 0.0)
    assert BaseMotion.from_spec(m.to_spec()).sample(0.6) == m.sample(0.6)
    assert BaseMotion.still().sample(1.0) == BaseSample.still()


def test_command_profile_absent_is_nan() -> None:
    c = CommandProfile(rate_el=Step(0.0, 0.0, 0.2), rate_az=Constant(0.1))
    rel, raz, ael, aaz = c.sample(0.5)
    assert (rel, raz) == (0.2, 0.1) and math.isnan(ael) and math.isnan(aaz)
    assert not c.has_angles and CommandProfile(angle_el=Constant(1.0)).has_angles
    again = CommandProfile.from_spec(c.to_spec())
    assert np.array_equal(np.array(again.sample(0.5)), np.array(c.sample(0.5)), equal_nan=True)


def test_core_modules_do_not_import_ros_or_yaml() -> None:
    from pathlib import Path

    import gimbal_plant.base as base
    import gimbal_plant.profiles as profiles

    for mod in (base, profiles):
        text = Path(mod.__file__).read_text()
        for name in ("rclpy", "mcap", "yaml"):
            assert f"import {name}" not in text and f"from {name}" not in text
