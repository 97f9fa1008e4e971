"""Write one run as a rosbag2 bag directory: ``<dir>/<dir name>_0.mcap`` plus ``metadata.yaml``.

Used by the recorder node (raw CDR as received) and by the in-process engine (ROS messages).
Format: MCAP profile ``ros2``; schemas ``ros2msg`` with complete definitions; channels ``cdr`` with
``offered_qos_profiles`` and ``topic_type_hash`` metadata; the ``rosbag2`` metadata record with the
serialized bag info; zstd-compressed chunks. A chunk is closed when it holds CHUNK_BYTES of
uncompressed records or FLUSH_INTERVAL_S of wall time has passed, and is then flushed to the OS, so
a killed writer loses at most its last open chunk (a streaming reader reads everything before it).
"""

from __future__ import annotations

import platform
import time
from collections.abc import Mapping
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from gimbal_ws.recording import cdr, msgdefs
from gimbal_ws.recording.bag import ROS_DISTRO, BagInfo, TopicInfo
from gimbal_ws.recording.qos import LOOP_QOS, Qos, qos_yaml

JOINT_STATES_TOPIC = "/gimbal/joint_states"
DERIVED_TYPES = {
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/robot_description": "std_msgs/msg/String",
}
# The latched topics as robot_state_publisher offers them (a player republishes them so).
DERIVED_QOS = {
    "/tf_static": Qos(durability="transient_local", depth=1),
    "/robot_description": Qos(durability="transient_local", depth=1),
}
CHUNK_BYTES = 256 * 1024  # ~200 control steps of the full gimbal graph per chunk
FLUSH_INTERVAL_S = 1.0
_VERSION_PACKAGES = (
    "gimbal_ws",
    "gimbal_common",
    "gimbal_plant",
    "gimbal_sensors",
    "gimbal_control",
    "rclpy",
    "mcap",
    "numpy",
)


def software_versions() -> dict[str, str]:
    """Versions of the Python and the packages that produce a run (MCAP metadata ``versions``)."""
    out = {"python": platform.python_version(), "ros_distro": ROS_DISTRO}
    for pkg in _VERSION_PACKAGES:
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            continue
    return out


def ros_type_name(msg: Any) -> str:
    """``pkg/msg/Type`` of an rclpy message instance."""
    cls = type(msg)
    pkg, ns = cls.__module__.split(".")[:2]
    return f"{pkg}/{ns}/{cls.__name__}"


class RunWriter:
    """A rosbag2-compatible MCAP bag for one run.

    ``metadata`` maps MCAP metadata record names (e.g. ``run``, ``scenario``, ``parameters``) to
    string dictionaries; a ``versions`` record is added unless given. Times are nanoseconds of
    simulation time.
    """

    def __init__(
        self,
        path: Path,
        metadata: Mapping[str, Mapping[str, str]] | None = None,
        *,
        chunk_bytes: int = CHUNK_BYTES,
        flush_interval_s: float = FLUSH_INTERVAL_S,
        derive_tf: bool = False,
    ) -> None:
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.path / f"{self.path.name}_0.mcap"
        for existing in (self.mcap_path, self.path / "metadata.yaml"):
            if existing.exists():
                raise FileExistsError(f"{existing} exists: a bag directory holds one run")
        self._file = open(self.mcap_path, "wb")  # noqa: SIM115 (closed in close())
        # Chunks are closed by this class (size or time), never by the mcap writer itself.
        self._mcap = McapWriter(self._file, chunk_size=2**62, compression=CompressionType.ZSTD)
        self._mcap.start(profile="ros2", library=f"gimbal_ws {software_versions().get('gimbal_ws', '')}")
        self._info = BagInfo(file_name=self.mcap_path.name)
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._chunk_bytes = chunk_bytes
        self._flush_interval = flush_interval_s
        self._pending = 0
        self._last_flush = time.monotonic()
        self._closed = False
        records = {k: dict(v) for k, v in (metadata or {}).items()}
        # /tf, /tf_static and /robot_description written with the joint states (gimbal_ws.recording.tf)
        self._tf = None
        if derive_tf:
            from gimbal_ws.recording.tf import TfDeriver, urdf_from_metadata

            self._tf = TfDeriver(urdf_from_metadata(records))
        records.setdefault("versions", software_versions())
        for name, data in records.items():
            self.add_metadata(name, data)

    # -- setup ---------------------------------------------------------------------------------
    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """An MCAP metadata record (string keys and values)."""
        bad = [k for k, v in data.items() if not isinstance(k, str) or not isinstance(v, str)]
        if bad:
            raise TypeError(f"metadata {name!r}: keys and values must be str (offending keys: {bad})")
        self._mcap.add_metadata(name, dict(data))

    def add_topic(self, topic: str, type_name: str, qos: Qos | list[Qos] | None = None) -> None:
        """Register a topic (idempotent); ``qos`` is what its publishers offer (default LOOP_QOS)."""
        if topic in self._channels:
            return
        full = msgdefs.normalize_type(type_name)
        schema_id = self._schemas.get(full)
        if schema_id is None:
            schema_id = self._mcap.register_schema(full, "ros2msg", msgdefs.full_definition(full).encode())
            self._schemas[full] = schema_id
        profiles = [LOOP_QOS] if qos is None else ([qos] if isinstance(qos, Qos) else list(qos))
        digest = msgdefs.type_hash(full)
        self._channels[topic] = self._mcap.register_channel(
            topic=topic,
            message_encoding="cdr",
            schema_id=schema_id,
            metadata={"offered_qos_profiles": qos_yaml(profiles), "topic_type_hash": digest},
        )
        self._info.topics[topic] = TopicInfo(topic, full, digest, profiles)

    @property
    def topics(self) -> dict[str, str]:
        return {name: t.type for name, t in self._info.topics.items()}

    # -- data ----------------------------------------------------------------------------------
    def write(self, topic: str, cdr: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Append one serialized (CDR) message of a registered topic."""
        if self._closed:
            raise RuntimeError(f"{self.mcap_path} is closed")
        channel = self._channels.get(topic)
        if channel is None:
            raise KeyError(f"topic {topic!r} not registered: call add_topic first")
        info = self._info.topics[topic]
        self._mcap.add_message(
            channel_id=channel,
            log_time=log_time_ns,
            data=bytes(cdr),
            publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
            sequence=info.count,
        )
        info.count += 1
        if self._tf is not None and topic == JOINT_STATES_TOPIC:
            for derived, data, t_ns in self._tf.on_joint_states(cdr):
                self.add_topic(derived, DERIVED_TYPES[derived], DERIVED_QOS.get(derived))
                self.write(derived, data, t_ns, t_ns)
        if self._info.start_ns is None or log_time_ns < self._info.start_ns:
            self._info.start_ns = log_time_ns
        if self._info.end_ns is None or log_time_ns > self._info.end_ns:
            self._info.end_ns = log_time_ns
        self._pending += len(cdr) + 31  # message record overhead in the chunk
        if self._pending >= self._chunk_bytes or time.monotonic() - self._last_flush >= self._flush_interval:
            self.flush()

    def write_message(self, topic: str, msg: Any, t_ns: int, qos: Qos | None = None) -> None:
        """Serialize an rclpy message (exact wire CDR) and append it; registers the topic on first use."""
        if topic not in self._channels:
            self.add_topic(topic, ros_type_name(msg), qos)
        self.write(topic, cdr.serialize(msg, self._info.topics[topic].type), t_ns, t_ns)

    def flush(self) -> None:
        """Close the open chunk and hand everything to the OS (survives a SIGKILL from here on)."""
        if self._closed:
            return
        self._mcap.flush()
        self._pending = 0
        self._last_flush = time.monotonic()

    def maybe_flush(self) -> None:
        """Flush if the open chunk is older than the flush interval (call from an idle timer)."""
        if self._pending and time.monotonic() - self._last_flush >= self._flush_interval:
            self.flush()

    # -- finish --------------------------------------------------------------------------------
    def counts(self) -> dict[str, int]:
        return {name: t.count for name, t in self._info.topics.items()}

    def close(self) -> dict[str, int]:
        """Write the rosbag2 record, summary and index, then ``metadata.yaml``; returns the counts."""
        if self._closed:
            return self.counts()
        self._mcap.add_metadata(
            "rosbag2", {"serialized_metadata": self._info.to_yaml(), "ROS_DISTRO": ROS_DISTRO}
        )
        self._mcap.finish()
        self._file.flush()
        self._file.close()
        self._closed = True
        self._info.write_metadata_yaml(self.path)
        return self.counts()

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> RunWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
