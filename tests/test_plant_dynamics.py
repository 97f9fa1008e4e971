"""rigid_body_accelerations (which evaluates the plant's one kernel, accelerations_fast) and the mass
matrix against Pinocchio (RNEA/CRBA)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from gimbal_plant.dynamics import (
    mass_matrix,
    rigid_body_accelerations,
)
from plant_helpers import random_inertia, random_state


def _chain() -> tuple[pin.Model, int, int]:
    """Base (spherical joint: velocity = base rate in P) -> RZ (azimuth, B) -> RY (elevation, A).

    Pinocchio's RZ(q) has rotation Rz(q) from parent to child, so C_BP = Rz(eta)^T as in eq (1);
    likewise C_AB = Ry(eps)^T. Common pivot, CG at the pivot, no gravity."""
    model = pin.Model()
    model.gravity.linear[:] = 0.0
    j0 = model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "base")
    model.appendBodyToJoint(j0, pin.Inertia(1e-3, np.zeros(3), np.eye(3) * 1e-3), pin.SE3.Identity())
    j1 = model.addJoint(j0, pin.JointModelRZ(), pin.SE3.Identity(), "azimuth")
    j2 = model.addJoint(j1, pin.JointModelRY(), pin.SE3.Identity(), "elevation")
    return model, j1, j2


def test_against_pinocchio_rnea_1000_random_states() -> None:
    rng = np.random.default_rng(20240601)
    model, j1, j2 = _chain()
    worst = 0.0
    for _ in range(1000):
        A, B = random_inertia(rng), random_inertia(rng)
        model.inertias[j1] = pin.Inertia(1.0, np.zeros(3), B)
        model.inertias[j2] = pin.Inertia(1.0, np.zeros(3), A)
        data = model.createData()
        s = random_state(rng)
        hdd, edd = rigid_body_accelerations(A, B, **s)
        quat = pin.Quaternion(pin.exp3(rng.normal(size=3))).coeffs()
        q = np.concatenate([quat, [s["eta"], s["eps"]]])
        v = np.concatenate([s["w_p"], [s["eta_d"], s["eps_d"]]])
        a = np.concatenate([s["w_p_dot"], [hdd, edd]])
        tau = pin.rnea(model, data, q, v, a)
        scale = abs(s["T_az"]) + abs(s["T_el"])
        worst = max(worst, abs(tau[3] - s["T_az"]) / scale, abs(tau[4] - s["T_el"]) / scale)
        # mass matrix (J_eq of (A.6) and the coupling term) against CRBA
        m = pin.crba(model, data, q)
        np.testing.assert_allclose(mass_matrix(A, B, s["eps"]), m[3:5, 3:5], rtol=1e-12, atol=1e-16)
    assert worst <= 1e-9, worst


@pytest.mark.parametrize("eps", [np.pi / 2, -np.pi / 2, np.pi / 2 + 1e-14])
def test_finite_at_elevation_ninety_degrees(eps: float) -> None:
    rng = np.random.default_rng(3)
    A, B = random_inertia(rng), random_inertia(rng)
    s = random_state(rng) | {"eps": eps}
    out = rigid_body_accelerations(A, B, **s)
    assert np.all(np.isfinite(out))
