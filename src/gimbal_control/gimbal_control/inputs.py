"""What the controller reads each step, as the node and the engine both assemble it.

``outer_axis_rate`` recovers the outer gimbal's inertial rate about k from the inner gimbal's rates
and ε (eq 5 inverted: ω_Bk = ω_Ad cos ε − ω_Ar sin ε); the node computes it from the /gimbal/los_rate
and /gimbal/joint_states it receives, and the engine calls the same function on the same numbers, so
both feed the pick-off bit-identical inputs.
"""

from __future__ import annotations

import math


def outer_axis_rate(eps: float, omega_ar: float, omega_ad: float) -> float:
    return omega_ad * math.cos(eps) - omega_ar * math.sin(eps)


class ControllerInputs:
    """Latest accepted value of each input (realtime mode; lockstep holds these for refused inputs)."""

    def __init__(self) -> None:
        self.latest: dict[str, tuple] = {}

    def set(self, key: str, values: tuple) -> None:
        self.latest[key] = tuple(float(v) for v in values)

    def get(self, key: str) -> tuple | None:
        return self.latest.get(key)

    def snapshot(self) -> dict[str, tuple] | None:
        return dict(self.latest) if self.latest else None
