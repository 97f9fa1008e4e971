"""Energy: the rigid-body equations conserve kinetic energy without torque, and with joint torques
and a moving base the change of kinetic energy equals the work of the joint torques plus the base's."""

from __future__ import annotations

import numpy as np
from gimbal_plant.dynamics import (
    body_rates,
    c_ab,
    c_bp,
    kinetic_energy,
    rigid_body_accelerations,
)
from plant_helpers import random_inertia
from scipy.integrate import solve_ivp


def test_kinetic_energy_constant_without_torque() -> None:
    rng = np.random.default_rng(11)
    A, B = random_inertia(rng), random_inertia(rng)
    zero = np.zeros(3)

    def f(t, y):
        hdd, edd = rigid_body_accelerations(A, B, y[0], y[1], y[2], y[3], zero, zero, 0.0, 0.0)
        return [y[2], y[3], hdd, edd]

    y0 = [0.3, 0.7, 2.0, -1.5]
    sol = solve_ivp(f, (0.0, 10.0), y0, method="DOP853", rtol=1e-13, atol=1e-14, dense_output=False)
    assert sol.success
    ke = [kinetic_energy(A, B, *body_rates(y[0], y[1], y[2], y[3], zero)[::-1]) for y in sol.y.T]
    ke0 = ke[0]
    assert ke0 > 0
    assert max(abs(k - ke0) for k in ke) <= 1e-9 * ke0


def test_energy_balance_with_torques_and_moving_base() -> None:
    rng = np.random.default_rng(12)
    A, B = random_inertia(rng), random_inertia(rng)

    def base(t):
        w = np.array([0.4 * np.sin(2 * t), 0.3 * np.cos(3 * t), 0.5 * np.sin(t + 0.5)])
        wd = np.array([0.8 * np.cos(2 * t), -0.9 * np.sin(3 * t), 0.5 * np.cos(t + 0.5)])
        return w, wd

    def torques(t):
        return 0.02 * np.sin(5 * t), -0.015 * np.cos(4 * t + 1)

    def f(t, y):
        eta, eps, eta_d, eps_d = y[:4]
        w, wd = base(t)
        taz, tel = torques(t)
        hdd, edd = rigid_body_accelerations(A, B, eta, eps, eta_d, eps_d, w, wd, taz, tel)
        # base's power: torque the base transmits to the gimbal pair (= rate of change of the pair's
        # angular momentum, Euler's equations per body, in B) dotted with w_p (in B)
        cbp, cab = c_bp(eta), c_ab(eps)
        wb = cbp @ w + [0, 0, eta_d]
        wa = cab @ wb + [0, eps_d, 0]
        dwb = cbp @ wd + np.cross(cbp @ w, [0, 0, eta_d]) + [0, 0, hdd]
        dwa = cab @ dwb + np.cross(cab @ wb, [0, eps_d, 0]) + [0, edd, 0]
        hdot_b = B @ dwb + np.cross(wb, B @ wb) + cab.T @ (A @ dwa + np.cross(wa, A @ wa))
        power = taz * eta_d + tel * eps_d + hdot_b @ (cbp @ w)
        return [eta_d, eps_d, hdd, edd, power]

    y0 = [0.1, -0.4, 0.5, 0.8, 0.0]
    sol = solve_ivp(f, (0.0, 3.0), y0, method="DOP853", rtol=1e-12, atol=1e-14)
    assert sol.success

    def ke(t, y):
        wb, wa = body_rates(y[0], y[1], y[2], y[3], base(t)[0])
        return kinetic_energy(A, B, wa, wb)

    ke0 = ke(0.0, sol.y[:, 0])
    scale = max(ke(t, y) for t, y in zip(sol.t, sol.y.T, strict=True))
    for t, y in zip(sol.t, sol.y.T, strict=True):
        assert abs(ke(t, y) - ke0 - y[4]) <= 1e-9 * scale
    assert abs(sol.y[4, -1]) > 1e-3 * scale  # the work is not trivially zero
