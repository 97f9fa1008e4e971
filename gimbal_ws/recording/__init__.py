"""Recording: rosbag2-compatible MCAP bags (writer, recorder node) and reading them back."""

from gimbal_ws.recording.qos import LOOP_QOS, Qos
from gimbal_ws.recording.writer import RunWriter, software_versions

__all__ = ["LOOP_QOS", "Qos", "RunWriter", "software_versions"]
