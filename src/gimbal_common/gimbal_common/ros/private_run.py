"""A run nothing outside can reach: the runner's word to its nodes (no rclpy here: the runner
imports it).

A run in a private domain with LOCALHOST discovery (``gimbal_ws.graph.runner``, unless opened for
hardware in the loop) is joined by no one, and nothing inside it asks its nodes' parameters, so
they start without parameter services and publish no /parameter_events
(``GimbalNode``; rclcpp's ``start_parameter_services(false)`` and
``start_parameter_event_publisher(false)``): six services a node and one event a parameter that
no one could use. Their parameters are read and checked as ever; ``up`` and an opened run keep
both.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

PRIVATE_RUN_ENV = "GIMBAL_WS_PRIVATE_RUN"


def mark_private(env: dict[str, str]) -> None:
    """Tell the nodes started with ``env`` that nothing outside their run reaches them."""
    env[PRIVATE_RUN_ENV] = "1"


def is_private(env: Mapping[str, str] = os.environ) -> bool:
    return env.get(PRIVATE_RUN_ENV) == "1"
