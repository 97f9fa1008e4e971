"""rosbag2 bag information (``metadata.yaml``, format version 9 as written by Jazzy)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gimbal_ws.recording.qos import Qos
from gimbal_ws.recording.yamlio import dump_yaml

BAG_VERSION = 9  # rosbag2 on Jazzy
ROS_DISTRO = "jazzy"


@dataclass
class TopicInfo:
    name: str
    type: str  # pkg/msg/Type
    type_hash: str
    qos: list[Qos]
    count: int = 0


@dataclass
class BagInfo:
    file_name: str
    topics: dict[str, TopicInfo] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    def to_dict(self) -> dict[str, Any]:
        """The ``rosbag2_bagfile_information`` mapping."""
        start = self.start_ns or 0
        duration = 0 if self.start_ns is None else int(self.end_ns or 0) - start
        count = self.message_count
        return {
            "version": BAG_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": [q.to_rosbag2() for q in t.qos],
                        "type_description_hash": t.type_hash,
                    },
                    "message_count": t.count,
                }
                for t in self.topics.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.file_name],
            "files": [
                {
                    "path": self.file_name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": count,
                }
            ],
            "custom_data": None,
            "ros_distro": ROS_DISTRO,
        }

    def to_yaml(self) -> str:
        return dump_yaml(self.to_dict(), sort_keys=False, default_flow_style=False)

    def metadata_yaml(self) -> str:
        """The text of ``metadata.yaml``."""
        return dump_yaml({"rosbag2_bagfile_information": self.to_dict()}, sort_keys=False)

    def write_metadata_yaml(self, bag_dir: Path, text: str | None = None) -> Path:
        """``metadata.yaml`` (``text``: its ``metadata_yaml()``, rendered before) written whole."""
        path = bag_dir / "metadata.yaml"
        tmp = path.with_suffix(".yaml.tmp")
        tmp.write_text(self.metadata_yaml() if text is None else text)
        tmp.replace(path)
        return path
