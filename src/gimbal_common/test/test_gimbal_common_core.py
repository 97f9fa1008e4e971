"""Core checks of gimbal_common: the wire format reads back what it writes."""

from __future__ import annotations

from gimbal_common.ros import wire


def test_joint_states_round_trip() -> None:
    data = wire.joint_states(1_500_000_000, (0.1, -0.2), (0.3, 0.4), (0.5, 0.6))
    assert wire.read_joint_state(data) == (
        1_500_000_000,
        ["azimuth", "elevation"],
        (0.1, -0.2),
        (0.3, 0.4),
        (0.5, 0.6),
    )
