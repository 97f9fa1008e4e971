"""Run traces as numpy arrays: what the engine returns and what the MCAP loader reads back.

One row per control step k (time ``t[k] = k * dt``). Every field, its columns, unit and the topic
it is recorded on are in ``gimbal_ws.rundata.layout.FIELDS`` (LOS quantities in the topic layout:
elevation = y, azimuth = z; joint quantities in joint order: azimuth, elevation). Missing signals
(e.g. no angle command in a rate run, or no motor current in a recording older than that topic)
are NaN.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from gimbal_ws.rundata.layout import BASE_COLUMNS, FIELD, JOINT_COLUMNS, LOS_COLUMNS, RATE_COLUMNS, RunMeta

__all__ = ["BASE_COLUMNS", "JOINT_COLUMNS", "LOS_COLUMNS", "RATE_COLUMNS", "RunTraces"]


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
    motor_position: np.ndarray  # (N, 2) rotor angles of a structural mode [azimuth, elevation], rad
    motor_velocity: np.ndarray  # (N, 2) their rates, rad/s
    shaft_torque: np.ndarray  # (N, 2) the shafts' torques on the payloads, N m
    motor_current: np.ndarray  # (N, 2) armature current [azimuth, elevation], A
    voltage: np.ndarray  # (N, 2) armature voltage command [azimuth, elevation], V
    disturbance_dynamic: np.ndarray  # (N, 2) cross-coupling / dynamic-unbalance torque [az, el], N m
    disturbance_static: np.ndarray  # (N, 2) static-unbalance torque [az, el], N m
    base_omega: np.ndarray  # (N, 3) base inertial angular rate in P, rad/s
    base_omega_dot: np.ndarray  # (N, 3) its derivative, rad/s^2
    base_linear_accel: np.ndarray  # (N, 3) base linear acceleration in P, m/s^2
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def run(self) -> RunMeta:
        """The run's typed metadata (scenario, loop, kind, dt, ...), from ``metadata``."""
        return RunMeta.from_record(self.metadata or {})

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
        """All NaN (``t`` zero), ``n`` rows: C-contiguous views of one block. One allocation of a
        run's ~40 arrays (a 20 s run: 6.7 MB) takes its pages in large enough pieces for the
        kernel's huge pages (numpy asks for them from 4 MB): ~100 page faults instead of ~1600, each
        dear on a VM (the run's start, bench/README.md)."""
        widths = {f.name: _WIDTH[f.name] for f in fields(cls) if f.name != "metadata"}
        block = np.empty(n * sum(max(w, 1) for w in widths.values()))
        arrays, at = {}, 0
        for name, w in widths.items():
            part = block[at : at + n * max(w, 1)]
            part.fill(0.0 if w == 0 else np.nan)
            arrays[name] = part if w == 0 else part.reshape(n, w)
            at += part.size
        return cls(**arrays)


_WIDTH = {name: FIELD[name].width for name in FIELD}
