"""Discrete PI: discretization, saturation, anti-windup, bumpless gain change."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gimbal_control.pi import PIController

DT = 1e-3


def test_tustin_is_exact_trapezoid_for_a_ramp() -> None:
    kp, ki, b = 0.5, 12.5, 3.0
    pi = PIController(kp, ki, DT, discretization="tustin")
    k = np.arange(2000)
    t = k * DT
    u = np.array([pi.step(b * tk) for tk in t])
    np.testing.assert_allclose(u, kp * b * t + ki * b * t**2 / 2, rtol=0, atol=1e-10)


def test_backward_euler_matches_its_closed_form_and_converges() -> None:
    kp, ki, b = 0.5, 12.5, 3.0
    pi = PIController(kp, ki, DT, discretization="backward_euler")
    t = np.arange(2000) * DT
    u = np.array([pi.step(b * tk) for tk in t])
    analytic = kp * b * t + ki * b * t**2 / 2
    # rectangle rule: sum_{j<=k} b t_j dt = b (t_k^2 + t_k dt) / 2: error Ki b t dt / 2, first order
    np.testing.assert_allclose(u - analytic, ki * b * t * DT / 2, atol=1e-10)


def test_step_response_constant_error() -> None:
    pi = PIController(40.0, 5.0, DT)
    u = [pi.step(1.0) for _ in range(1001)]
    # tustin with e_{-1} = 0: I_k = Ki dt (k + 1/2) -> at t = 1 s: 40 + 5 * 1.0005
    assert u[1000] == pytest.approx(40.0 + 5.0 * (1000.5 * DT), rel=1e-12)


def test_saturation() -> None:
    pi = PIController(100.0, 0.0, DT, limit=27.0)
    assert pi.step(1.0) == 27.0 and pi.saturated
    assert pi.step(-1.0) == -27.0
    assert pi.step(0.1) == pytest.approx(10.0) and not pi.saturated


def _settling_after_windup(mode: str) -> float:
    """Integrator plant y' = u (|u| <= 1) driven to a 5-unit step: saturated for ~5 s; 2 % settling time."""
    pi = PIController(1.0, 2.0, DT, limit=1.0, anti_windup=mode, back_calculation_gain=10.0)
    y, ys = 0.0, []
    for _ in range(40000):
        u = pi.step(5.0 - y)
        y += u * DT
        ys.append(y)
    ys = np.array(ys)
    outside = np.nonzero(np.abs(ys - 5.0) > 0.1)[0]
    return (outside[-1] + 1) * DT


def test_each_anti_windup_mode_recovers_faster_than_none() -> None:
    t_none = _settling_after_windup("none")
    t_bc = _settling_after_windup("back_calculation")
    t_cond = _settling_after_windup("conditional")
    assert t_bc < 0.8 * t_none, (t_bc, t_none)
    assert t_cond < 0.8 * t_none, (t_cond, t_none)


def test_bumpless_gain_change() -> None:
    pi = PIController(0.5, 12.5, DT)
    for _ in range(500):
        u_before = pi.step(0.2)
    integral = pi.integral
    pi.set_gains(0.5, 50.0)
    assert pi.integral == integral
    u_after = pi.step(0.2)
    # only one sample's worth of the new integral slope: no jump by (50 - 12.5) * integral of error
    assert abs(u_after - u_before) == pytest.approx(50.0 * DT * 0.2, rel=1e-9)


def test_reset_and_bad_inputs() -> None:
    pi = PIController(1.0, 1.0, DT)
    pi.step(1.0)
    pi.reset()
    assert pi.integral == 0.0 and pi.step(0.0) == 0.0
    with pytest.raises(ValueError, match="finite"):
        pi.step(math.nan)
    with pytest.raises(ValueError, match="anti_windup"):
        PIController(1.0, 1.0, DT, anti_windup="clamp")
    with pytest.raises(ValueError, match="ki"):
        pi.set_gains(1.0, -1.0)
