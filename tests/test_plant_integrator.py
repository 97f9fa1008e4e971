"""GimbalPlant.step (ETDRK4) against scipy's Radau, convergence on halving the step, outputs."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from gimbal_common.timebase import step_count, step_time
from gimbal_plant.base import BaseSample
from gimbal_plant.dynamics import rigid_body_accelerations
from gimbal_plant.params import IntegratorParams, PlantParams
from gimbal_plant.plant import GimbalPlant
from scipy.integrate import solve_ivp

DT = 1e-3


def _base(t: float) -> BaseSample:
    w = (0.3 * math.sin(3 * t), 0.2 * math.cos(2 * t) + 0.1, 0.25 * math.sin(5 * t + 1))
    wd = (0.9 * math.cos(3 * t), -0.4 * math.sin(2 * t), 1.25 * math.cos(5 * t + 1))
    return BaseSample(w, wd, (30.0 * 9.81, 20.0, -15.0))


def _reference_rhs(p: PlantParams, u: tuple[float, float], b: BaseSample):
    """Independent right-hand side: the contract function, motor equations and eq (15) written out."""
    A, B = p.body_inertias()
    ma, me = p.motor_azimuth, p.motor_elevation
    w0, wd, acc = np.array(b.omega), np.array(b.omega_dot), b.linear_accel
    a_v, th = math.hypot(acc[0], acc[2]), math.atan2(acc[2], acc[0])
    a_h, ps = math.hypot(acc[0], acc[1]), math.atan2(-acc[1], acc[0])

    def f(t, x):
        eta, eps, eta_d, eps_d, i_az, i_el = x[:6]
        t_el = me.torque_constant * i_el + p.inner.mass * a_v * p.inner.cg_offset * math.cos(
            th + eps + p.inner.cg_angle
        )
        t_az = ma.torque_constant * i_az + p.outer.mass * a_h * p.outer.cg_offset * math.cos(
            ps + eta + p.outer.cg_angle
        )
        hdd, edd = rigid_body_accelerations(A, B, eta, eps, eta_d, eps_d, w0 + wd * t, wd, t_az, t_el)
        wb_n = math.cos(eta) * (w0[0] + wd[0] * t) + math.sin(eta) * (w0[1] + wd[1] * t)
        wb_e = -math.sin(eta) * (w0[0] + wd[0] * t) + math.cos(eta) * (w0[1] + wd[1] * t)
        wb_k = w0[2] + wd[2] * t + eta_d
        return [
            eta_d, eps_d, hdd, edd,
            (u[0] - ma.resistance * i_az - ma.back_emf_constant * eta_d) / ma.inductance,
            (u[1] - me.resistance * i_el - me.back_emf_constant * eps_d) / me.inductance,
            wb_e + eps_d,
            math.sin(eps) * wb_n + math.cos(eps) * wb_k,
        ]  # fmt: skip

    return f


def _run_plant(p: PlantParams, volts: np.ndarray) -> np.ndarray:
    plant = GimbalPlant(p)
    plant.reset(eta=0.3, eps=0.5, eta_d=0.2, eps_d=-0.1)
    out = [plant.state]
    for k, (va, ve) in enumerate(volts):
        plant.step(va, ve, _base(step_time(k, DT)), DT)
        out.append(plant.state)
    return np.array(out)


def _accuracy_vs_reference(duration: float, method: str = "Radau", independent: bool = False) -> float:
    """Largest rate error of GimbalPlant.step against solve_ivp restarted at every ZOH step.

    independent=True uses the numpy contract RHS above (slow); else the plant's own scalar RHS
    (equal to the contract to 1e-12, test_plant_dynamics), which keeps Radau affordable."""
    rng = np.random.default_rng(5)
    n = step_count(duration, DT)
    volts = rng.uniform(-12.0, 12.0, (n, 2))
    p = PlantParams()
    ours = _run_plant(p, volts)
    x = ours[0][:8].copy()  # the rigid plant's state (the rotors' entries unused)
    worst = 0.0
    plant = GimbalPlant(p)
    for k in range(n):
        b = _base(step_time(k, DT))
        if independent:
            f = _reference_rhs(p, tuple(volts[k]), b)
        else:
            u, w0, wd = tuple(volts[k]), b.omega, b.omega_dot

            def f(t, y, u=u, w0=w0, wd=wd, b=b):
                w = (w0[0] + wd[0] * t, w0[1] + wd[1] * t, w0[2] + wd[2] * t)
                return plant.derivative(y, u[0], u[1], w, wd, b.linear_accel)[:8]

        tol = dict(rtol=1e-10, atol=1e-12) if method == "Radau" else dict(rtol=1e-12, atol=1e-14)
        sol = solve_ivp(f, (0.0, DT), x, method=method, **tol)
        x = sol.y[:, -1]
        worst = max(worst, abs(x[2] - ours[k + 1][2]), abs(x[3] - ours[k + 1][3]))
    return worst


def test_accuracy_vs_radau_short() -> None:
    assert _accuracy_vs_reference(0.03, "Radau") < 1e-7


def test_accuracy_vs_independent_rhs_dop853() -> None:
    assert _accuracy_vs_reference(0.05, "DOP853", independent=True) < 1e-7


def test_accuracy_vs_dop853_quarter_second() -> None:
    assert _accuracy_vs_reference(0.25, "DOP853") < 1e-7


@pytest.mark.expensive
def test_accuracy_vs_radau_2s() -> None:
    """The issue's bound: 2 s, Radau rtol 1e-10 (about 3 minutes on the 2-core machine)."""
    assert _accuracy_vs_reference(2.0, "Radau") < 1e-7


def test_convergence_when_step_halved() -> None:
    rng = np.random.default_rng(8)
    volts = rng.uniform(-12.0, 12.0, (300, 2))
    runs = {}
    for sub in (1, 2, 4, 16):
        p = dataclasses.replace(PlantParams(), integrator=IntegratorParams(sub))
        runs[sub] = _run_plant(p, volts)
    e = {s: np.abs(runs[s][:, 2:4] - runs[16][:, 2:4]).max() for s in (1, 2, 4)}
    assert e[1] < 1e-7
    assert e[1] / e[2] > 8.0 and e[2] / e[4] > 8.0, e  # close to 4th order


def test_los_angles_integrate_inertial_rates() -> None:
    plant = GimbalPlant()
    b = BaseSample((0.0, 0.0, 0.2), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    for _ in range(500):
        plant.step(0.0, 0.0, b, DT)
    # still gimbal motor-free coasting with a base yaw: the LOS angle follows the integrated w_Ad
    out = plant.outputs(b)
    assert out.los_angle_d != 0.0
    assert abs(out.omega_A[2] - (b.omega[2] + out.eta_d) * math.cos(out.eps)) < 1e-12


def test_outputs_disturbance_split() -> None:
    plant = GimbalPlant()
    plant.reset(eta=0.4, eps=0.6, eta_d=1.0, eps_d=-2.0, i_az=0.3, i_el=-0.2)
    b = BaseSample((0.2, -0.1, 0.3), (1.0, 0.5, -0.7), (100.0, 10.0, 5.0))
    o = plant.outputs(b)
    p = plant.params
    A, B = p.body_inertias()
    t_az = o.torque_motor_az + o.disturbance_static_az
    t_el = o.torque_motor_el + o.disturbance_static_el
    hdd, edd = rigid_body_accelerations(
        A, B, o.eta, o.eps, o.eta_d, o.eps_d, b.omega, b.omega_dot, t_az, t_el
    )
    s, c = math.sin(o.eps), math.cos(o.eps)
    j_eq = B[2, 2] + A[0, 0] * s * s + A[2, 2] * c * c - A[0, 2] * math.sin(2 * o.eps)
    assert o.disturbance_dynamic_az == pytest.approx(j_eq * (b.omega_dot[2] + hdd) - t_az, rel=1e-12)
    dw_ae = (
        -math.sin(o.eta) * b.omega_dot[0] + math.cos(o.eta) * b.omega_dot[1] - o.omega_B[0] * o.eta_d + edd
    )
    assert o.disturbance_dynamic_el == pytest.approx(A[1, 1] * dw_ae - t_el, rel=1e-12)
    assert o.torque_motor_az == pytest.approx(0.85 * 0.3)


def test_timebase() -> None:
    assert step_time(1500, 1e-3) == 1500 * 1e-3
    assert step_count(2.0, 1e-3) == 2000
    assert step_count(0.0015, 1e-3) == 2
    with pytest.raises(ValueError):
        step_count(1.0, 0.0)


def test_step_rejects_bad_dt_and_clips_voltage() -> None:
    plant = GimbalPlant()
    with pytest.raises(ValueError):
        plant.step(0.0, 0.0, BaseSample.still(), 0.0)
    plant.step(100.0, -100.0, BaseSample.still(), DT)
    assert plant.last_applied_voltage == (27.0, -27.0)


def test_base_next_uses_the_secant_slope() -> None:
    """step(..., base_next) equals a step whose omega_dot is the secant (w_k+1 - w_k)/dt; for a
    base ramp (constant w_dot) both forms agree."""
    b0 = _base(0.0)
    b1 = _base(DT)
    secant = tuple((y - x) / DT for x, y in zip(b0.omega, b1.omega, strict=True))
    p1, p2 = GimbalPlant(), GimbalPlant()
    p1.reset(eps=0.4, eta_d=0.3)
    p2.reset(eps=0.4, eta_d=0.3)
    p1.step(3.0, -2.0, b0, DT, base_next=b1)
    p2.step(3.0, -2.0, BaseSample(b0.omega, secant, b0.linear_accel), DT)
    assert p1.state == p2.state
    ramp0 = BaseSample((0.1, 0.2, 0.3), (1.0, -0.5, 0.25), (0.0, 0.0, 0.0))
    ramp1 = BaseSample(
        tuple(w + wd * DT for w, wd in zip(ramp0.omega, ramp0.omega_dot, strict=True)), ramp0.omega_dot
    )
    p1.reset()
    p2.reset()
    p1.step(1.0, 1.0, ramp0, DT, base_next=ramp1)
    p2.step(1.0, 1.0, ramp0, DT)
    assert np.allclose(p1.state, p2.state, rtol=1e-12, atol=1e-15)
