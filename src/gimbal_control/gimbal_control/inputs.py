"""What the controller reads each step, as the node and the engine both assemble it.

``outer_axis_rate`` recovers the outer gimbal's inertial rate about k from the inner gimbal's rates
and ε (eq 5 inverted: ω_Bk = ω_Ad cos ε − ω_Ar sin ε); the node computes it from the /gimbal/los_rate
and /gimbal/joint_states it receives, and the engine calls the same function on the same numbers, so
both feed the pick-off bit-identical inputs.
"""

from __future__ import annotations

from gimbal_control.kernels import outer_axis_rate

__all__ = ["ControllerInputs", "outer_axis_rate"]


class ControllerInputs:
    """Latest accepted value of each input (realtime mode; lockstep holds these for refused inputs)."""

    def __init__(self) -> None:
        self.latest: dict[str, tuple] = {}

    def set(self, key: str, values: tuple) -> tuple:
        """Hold ``values`` (as floats) as the latest of ``key``; returns what is held."""
        held = self.latest[key] = tuple(map(float, values))
        return held

    def get(self, key: str) -> tuple | None:
        return self.latest.get(key)

    def snapshot(self) -> dict[str, tuple] | None:
        return dict(self.latest) if self.latest else None
