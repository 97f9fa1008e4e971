"""Base (platform P) motion as seen by the plant: one sample per control step.

Frame P is the paper's (i, j, k) body frame, k down (FRD). Within a step the plant uses
omega(t) = omega_k + omega_dot_k (t - t_k) and holds omega_dot_k and linear_accel.
"""

from __future__ import annotations

from dataclasses import dataclass

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class BaseSample:
    """Base inertial angular rate (rad/s), its derivative (rad/s^2), linear acceleration (m/s^2), frame P."""

    omega: Vec3 = (0.0, 0.0, 0.0)
    omega_dot: Vec3 = (0.0, 0.0, 0.0)
    linear_accel: Vec3 = (0.0, 0.0, 0.0)

    @classmethod
    def still(cls) -> BaseSample:
        """A base at rest: no rotation, no acceleration."""
        return cls()
