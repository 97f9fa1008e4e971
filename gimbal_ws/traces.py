"""Run traces as numpy arrays: what the engine returns and what the MCAP loader reads back.

One row per control step k (time ``t[k] = k * dt``). Column order is fixed and documented per field;
LOS quantities follow the topic layout (elevation = y, azimuth = z), joint quantities follow the
joint order (azimuth, elevation). Missing signals (e.g. no angle command in a rate run) are NaN.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

LOS_COLUMNS = ("elevation", "azimuth")  # cmd_los_rate, cmd_los_angle, los_angle
RATE_COLUMNS = ("r", "e", "d")  # los_rate, gyro (frame gimbal_inner / A)
JOINT_COLUMNS = ("azimuth", "elevation")  # joint_*, motor_torque, voltage, disturbance_*
BASE_COLUMNS = ("x", "y", "z")  # base_* in frame base (P: i, j, k)


@dataclass
class RunTraces:
    t: np.ndarray  # (N,) simulation time, s
    cmd_los_rate: np.ndarray  # (N, 2) commanded inertial LOS rate [elevation, azimuth], rad/s
    cmd_los_angle: np.ndarray  # (N, 2) commanded LOS angle [elevation, azimuth], rad
    los_rate: np.ndarray  # (N, 3) true inertial rate of the inner gimbal in A [r, e, d], rad/s
    los_angle: np.ndarray  # (N, 2) integrated inertial LOS angle [elevation, azimuth], rad
    gyro: np.ndarray  # (N, 3) gyro-measured rate [r, e, d], rad/s
    joint_position: np.ndarray  # (N, 2) [azimuth η, elevation ε], rad
    joint_velocity: np.ndarray  # (N, 2) relative joint rates [η̇, ε̇], rad/s
    motor_torque: np.ndarray  # (N, 2) motor torque [azimuth, elevation], N m
    voltage: np.ndarray  # (N, 2) armature voltage command [azimuth, elevation], V
    disturbance_dynamic: np.ndarray  # (N, 2) cross-coupling / dynamic-unbalance torque [az, el], N m
    disturbance_static: np.ndarray  # (N, 2) static-unbalance torque [az, el], N m
    base_omega: np.ndarray  # (N, 3) base inertial angular rate in P, rad/s
    base_omega_dot: np.ndarray  # (N, 3) its derivative, rad/s^2
    base_linear_accel: np.ndarray  # (N, 3) base linear acceleration in P, m/s^2
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def n_steps(self) -> int:
        return int(self.t.shape[0])

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array field by name (for comparisons and exports)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "metadata"}

    def held(self) -> RunTraces:
        """A copy where each missing sample (NaN) holds the column's last value: what a node reading
        "the latest message" saw. For realtime recordings, whose topics are not sampled on one grid."""
        out = RunTraces(**{k: v.copy() for k, v in self.arrays().items()}, metadata=dict(self.metadata))
        for arr in out.arrays().values():
            if arr.ndim == 2 and np.isfinite(arr).any():
                for col in range(arr.shape[1]):
                    x = arr[:, col]
                    idx = np.where(np.isfinite(x), np.arange(x.size), 0)
                    np.maximum.accumulate(idx, out=idx)
                    arr[:, col] = x[idx]
        return out

    @classmethod
    def empty(cls, n: int) -> RunTraces:
        widths = {f.name: _WIDTH[f.name] for f in fields(cls) if f.name != "metadata"}
        return cls(
            **{name: (np.zeros(n) if w == 0 else np.full((n, w), np.nan)) for name, w in widths.items()}
        )


_WIDTH = {
    "t": 0,
    "cmd_los_rate": 2,
    "cmd_los_angle": 2,
    "los_rate": 3,
    "los_angle": 2,
    "gyro": 3,
    "joint_position": 2,
    "joint_velocity": 2,
    "motor_torque": 2,
    "voltage": 2,
    "disturbance_dynamic": 2,
    "disturbance_static": 2,
    "base_omega": 3,
    "base_omega_dot": 3,
    "base_linear_accel": 3,
}
