"""Gimbal kinematics (eqs 4, 5) used to set initial conditions."""

from __future__ import annotations

import math
from collections.abc import Sequence


def stabilized_joint_rates(eta: float, eps: float, omega_p: Sequence[float]) -> tuple[float, float]:
    """Relative joint rates (η̇, ε̇) that hold the line of sight inertially still (ω_Ae = ω_Ad = 0)
    on a base turning at ω_p (frame P): ε̇ = −ω_Be (eq 5b) and ω_Bk = −ω_Bn tan ε (eq 5c = 0),
    so η̇ = ω_Bk − ω_pk (eq 4c). Undefined at ε = ±90° (the azimuth axis is then the LOS)."""
    w_i, w_j, w_k = (float(v) for v in omega_p)
    w_bn = w_i * math.cos(eta) + w_j * math.sin(eta)  # eq (4a)
    w_be = -w_i * math.sin(eta) + w_j * math.cos(eta)  # eq (4b)
    c = math.cos(eps)
    if abs(c) < 1e-6:
        raise ValueError("a stabilized start is undefined at elevation ±90 deg (gimbal lock)")
    w_bk = -w_bn * math.sin(eps) / c
    return w_bk - w_k, -w_be
