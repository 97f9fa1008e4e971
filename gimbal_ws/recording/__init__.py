"""Recording: rosbag2-compatible MCAP bags (writer, recorder node) and reading them back.

The package's names are imported on first use (PEP 562): the by-hand verbs take only ``msgdefs``
from here, and the writer's imports (numpy, mcap: 5.7 s of a ``topic echo`` on the loaded 2-core
machine) are not theirs to pay.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from gimbal_ws.recording.qos import LOOP_QOS, Qos
    from gimbal_ws.recording.writer import RunWriter, software_versions

__all__ = ["LOOP_QOS", "Qos", "RunWriter", "software_versions"]
_HOMES = {"LOOP_QOS": "qos", "Qos": "qos", "RunWriter": "writer", "software_versions": "writer"}


def __getattr__(name: str) -> Any:
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(f"{__name__}.{_HOMES[name]}"), name)
