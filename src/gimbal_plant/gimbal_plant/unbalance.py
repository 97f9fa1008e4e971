"""Static mass unbalance torques, eq (15).

The base linear acceleration a (frame P, m/s^2) is decomposed into the planes the paper uses
(docs/model.md, "Static unbalance"):
  vertical plane (i, k):   a_v = |(a_i, a_k)|, theta_m = atan2(a_k, a_i)   (positive toward +k, down)
  horizontal plane (i, j): a_h = |(a_i, a_j)|, psi_m = atan2(-a_j, a_i)   (positive toward -j)
With these senses eq (15) is exactly the torque of the inertial force -m a (a in the named plane)
on a CG offset R in the gimbal's own plane: A's CG at angle -(pi/2 + theta_EL) from r toward d
(elevation; exact for eta = 0, where the (i, k) plane is B's (n, k) plane), B's CG at pi/2 + theta_AZ
from n toward e (azimuth). See docs/model.md.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from gimbal_plant.kernels import static_unbalance, unbalance_terms


def plane_components(linear_accel: Sequence[float]) -> tuple[float, float, float, float]:
    """(a_v, theta_m, a_h, psi_m) of a base acceleration given in frame P."""
    ai, aj, ak = (float(x) for x in linear_accel)
    a_v = math.hypot(ai, ak)
    a_h = math.hypot(ai, aj)
    theta_m = math.atan2(ak, ai) if a_v > 0.0 else 0.0
    psi_m = math.atan2(-aj, ai) if a_h > 0.0 else 0.0
    return a_v, theta_m, a_h, psi_m


def static_unbalance_torques(
    eta: float,
    eps: float,
    linear_accel: Sequence[float],
    m_el: float,
    r_el: float,
    theta_el: float,
    m_az: float,
    r_az: float,
    theta_az: float,
) -> tuple[float, float]:
    """(T_S-AZ about k, T_S-EL about e), N m, eq (15):
    T_S-EL = m_EL a_v R_EL cos(theta_m + eps + theta_EL), T_S-AZ = m_AZ a_h R_AZ cos(psi_m + eta + theta_AZ).
    """
    k_el, ph_el, k_az, ph_az = unbalance_terms(
        m_el, r_el, theta_el, m_az, r_az, theta_az, *plane_components(linear_accel)
    )
    return static_unbalance(k_az, ph_az, eta), static_unbalance(k_el, ph_el, eps)
