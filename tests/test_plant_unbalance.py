"""Static unbalance, eq (15), against values computed by hand with Table 4's numbers."""

from __future__ import annotations

import math

import pytest
from gimbal_plant.base import BaseSample
from gimbal_plant.plant import GimbalPlant
from gimbal_plant.unbalance import plane_components, static_unbalance_torques

G = 9.80665


@pytest.mark.parametrize(
    ("a_g", "expected"),
    # m a R cos(theta): 1 kg * a_m * 0.00076 m * cos(0.0001 rad) = 0.0074532 a_m[g] N m (by hand)
    [(100, 0.7453054), (200, 1.4906108), (300, 2.2359162), (400, 2.9812216)],
)
def test_table4_axial_acceleration_loads_both_channels(a_g: float, expected: float) -> None:
    t_az, t_el = static_unbalance_torques(
        0.0, 0.0, (a_g * G, 0.0, 0.0), 1.0, 0.00076, 0.0001, 1.0, 0.00076, 0.0001
    )
    assert t_el == pytest.approx(expected, rel=1e-6)
    assert t_az == pytest.approx(expected, rel=1e-6)


def test_angles_enter_as_eq15() -> None:
    # eps = 0.5: 1 * 980.665 * 0.00076 * cos(0.5001) = 0.65400... ; eta = -0.3: cos(-0.2999)
    t_az, t_el = static_unbalance_torques(
        -0.3, 0.5, (100 * G, 0.0, 0.0), 1.0, 0.00076, 0.0001, 2.0, 0.001, 0.0
    )
    assert t_el == pytest.approx(0.7453054 * math.cos(0.5001), rel=1e-6)
    assert t_az == pytest.approx(2.0 * 980.665 * 0.001 * math.cos(-0.3), rel=1e-12)


def test_plane_decomposition_conventions() -> None:
    # k points down: an acceleration along +k has theta_m = +pi/2 and no horizontal component
    a_v, theta_m, a_h, psi_m = plane_components((0.0, 0.0, 5.0))
    assert (a_v, theta_m, a_h) == (5.0, pytest.approx(math.pi / 2), 0.0)
    a_v, theta_m, a_h, psi_m = plane_components((3.0, 4.0, 0.0))
    assert a_v == 3.0 and theta_m == 0.0 and a_h == 5.0
    assert psi_m == pytest.approx(-math.atan2(4.0, 3.0))
    assert plane_components((0.0, 0.0, 0.0)) == (0.0, 0.0, 0.0, 0.0)


def test_plant_reports_static_disturbance() -> None:
    plant = GimbalPlant()
    out = plant.outputs(BaseSample((0, 0, 0), (0, 0, 0), (400 * G, 0.0, 0.0)))
    assert out.disturbance_static_el == pytest.approx(2.9812216, rel=1e-6)
    assert out.disturbance_static_az == pytest.approx(2.9812216, rel=1e-6)
    assert out.disturbance_dynamic_el == pytest.approx(0.0, abs=1e-15)
