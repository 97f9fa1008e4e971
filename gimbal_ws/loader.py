"""Load a recorded run back: ``load_traces`` (numpy, ``RunTraces``) and pandas helpers for notebooks.

Row k of the traces is control step k, found from each message's header stamp
(k = round((stamp - t_0) / dt), t_0 = the first ``/gimbal/joint_states`` stamp, dt from the ``run``
metadata or else the median stamp spacing of that topic). Per-joint voltage messages are merged
by joint name. Messages stamped beyond the plant's last step (the base-motion node runs one step
ahead, the gyro publishes y_{k+1}) are dropped.
"""

from __future__ import annotations

import struct
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from gimbal_common.ros import ports, topics, wire
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from gimbal_ws.errors import UserError
from gimbal_ws.recording.fastdecode import has_chunk_index, iter_chunk_messages
from gimbal_ws.recording.reader import iter_decoded, read_summary, require_gimbal_run
from gimbal_ws.traces import RunTraces


def _stamp_ns(msg: Any) -> int:
    t = msg.clock if hasattr(msg, "clock") else msg.header.stamp
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def _xyz(v: Any) -> tuple[float, float, float]:
    return (v.x, v.y, v.z)


def _normalize(msg: Any) -> tuple:
    """A generically decoded message as the tuple ``gimbal_common.ros.wire`` reads for its type."""
    s = _stamp_ns(msg)
    if hasattr(msg, "clock"):
        return (s,)
    if hasattr(msg, "vector"):
        return (s, *_xyz(msg.vector))
    if hasattr(msg, "twist"):
        return (s, *_xyz(msg.twist.linear), *_xyz(msg.twist.angular))
    if hasattr(msg, "accel"):
        return (s, *_xyz(msg.accel.linear), *_xyz(msg.accel.angular))
    if hasattr(msg, "angular_velocity"):
        return (s, *_xyz(msg.angular_velocity))
    if hasattr(msg, "effort"):
        return (s, list(msg.name), tuple(msg.position), tuple(msg.velocity), tuple(msg.effort))
    return (s,)


_VECTOR_FIELD = {"/gimbal/cmd/los_rate": "cmd_los_rate", "/gimbal/cmd/los_angle": "cmd_los_angle"}


def _joint_cols(
    names: list[str], values: tuple[float, ...], keys: tuple[str, ...]
) -> list[tuple[int, float]]:
    got = dict(zip(names, values, strict=False))
    return [(i, got[j]) for i, j in enumerate(keys) if j in got]


def _rows(topic: str, m: tuple) -> dict[str, list[tuple[int, float]]]:
    """Trace field -> [(column, value)] carried by one message (as the tuple of ``_normalize``)."""
    if topic in ("/gimbal/cmd/los_rate", "/gimbal/cmd/los_angle", "/gimbal/los_angle"):
        return {_VECTOR_FIELD.get(topic, "los_angle"): [(0, m[2]), (1, m[3])]}
    if topic == "/gimbal/los_rate":
        return {"los_rate": [(0, m[1]), (1, m[2]), (2, m[3])]}
    if topic == "/gimbal/gyro":
        return {"gyro": [(0, m[1]), (1, m[2]), (2, m[3])]}
    if topic == "/base/twist":
        return {"base_omega": [(0, m[4]), (1, m[5]), (2, m[6])]}
    if topic == "/base/accel":
        return {
            "base_omega_dot": [(0, m[4]), (1, m[5]), (2, m[6])],
            "base_linear_accel": [(0, m[1]), (1, m[2]), (2, m[3])],
        }
    if topic == "/gimbal/joint_states":
        _, names, position, velocity, effort = m
        return {
            "joint_position": _joint_cols(names, position, topics.JOINTS),
            "joint_velocity": _joint_cols(names, velocity, topics.JOINTS),
            "motor_torque": _joint_cols(names, effort, topics.JOINTS),
        }
    if topic == "/gimbal/motor/voltage":
        return {"voltage": _joint_cols(m[1], m[4], topics.JOINTS)}
    if topic == "/gimbal/disturbance":
        return {
            f"disturbance_{kind}": _joint_cols(m[1], m[4], tuple(f"{j}/{kind}" for j in topics.JOINTS))
            for kind in ("dynamic", "static")
        }
    return {}


def iter_normalized(path: Path, topics: list[str]) -> Iterator[tuple[str, int, tuple]]:
    """``(topic, log_time_ns, values)`` in file order (chunk by chunk; the caller orders by log
    time: mcap's log-time merge queue costs more than the decoding): the fixed types decoded
    straight from their CDR (``gimbal_common.ros.wire``, the nodes' readers), anything else (or
    data they refuse) by the generic decoder."""
    factory = DecoderFactory()
    generic: dict[int, Any] = {}
    try:
        with path.open("rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if has_chunk_index(reader):
                wanted = {cid for cid, c in summary.channels.items() if c.topic in topics}
                records = iter_chunk_messages(reader, wanted)
            else:
                records = (
                    (channel.id, message.log_time, message.data)
                    for _s, channel, message in reader.iter_messages(topics=topics, log_time_order=False)
                )
            for cid, log_time, data in records:
                channel = summary.channels[cid]
                schema = summary.schemas.get(channel.schema_id)
                fast = wire.READERS.get(schema.name) if schema is not None else None
                values = None
                if fast is not None and channel.message_encoding == "cdr":
                    try:
                        values = fast(data)
                    except wire.WireError:
                        values = None
                if values is None:
                    decode = generic.get(channel.schema_id)
                    if decode is None:
                        decode = factory.decoder_for(channel.message_encoding, schema)
                        if decode is None:
                            raise ValueError(f"no decoder for {channel.message_encoding} {channel.topic}")
                        generic[channel.schema_id] = decode
                    values = _normalize(decode(data))
                yield channel.topic, log_time, values
    except (McapError, EOFError, ValueError, struct.error) as exc:
        raise UserError(f"{path}: cannot decode messages ({type(exc).__name__}: {exc})") from None


def load_traces(path: Path | str) -> RunTraces:
    """Decode a recorded gimbal run into ``RunTraces`` (one row per control step)."""
    summary = read_summary(path)
    require_gimbal_run(summary)
    present = [
        t.name
        for t in summary.topics
        if t.name in ports.RECORDED and t.name not in ("/clock", "/diagnostics")
    ]
    # field -> (log time, stamp, col, value)
    samples: dict[str, list[tuple[int, int, int, float]]] = defaultdict(list)
    step_stamps: list[int] = []
    for topic, log_time, values in iter_normalized(summary.path, present):
        s = values[0]
        if topic == ports.STEP_TOPIC:
            step_stamps.append(s)
        for field, cols in _rows(topic, values).items():
            samples[field].extend((log_time, s, c, v) for c, v in cols)
    stamps = np.unique(np.asarray(step_stamps, dtype=np.int64))
    dt_ns = _dt_ns(summary.metadata, stamps, summary.path)
    t0 = int(stamps[0])
    n = int(round((int(stamps[-1]) - t0) / dt_ns)) + 1
    traces = RunTraces.empty(n)
    traces.t = (t0 + np.arange(n) * dt_ns) / 1e9
    for field, rows in samples.items():
        # Log-time order (file order breaks ties, as mcap's ordered reader does): of two messages for
        # the same cell, the later one wins.
        order = np.argsort(np.asarray([r[0] for r in rows], dtype=np.int64), kind="stable")
        arr = np.asarray([r[1:] for r in rows], dtype=float)[order]
        k = np.rint((arr[:, 0] - t0) / dt_ns).astype(np.int64)
        keep = (k >= 0) & (k < n)
        getattr(traces, field)[k[keep], arr[keep, 1].astype(int)] = arr[keep, 2]
    traces.metadata = run_metadata(summary.metadata)
    traces.metadata["source"] = {"path": str(summary.path), "dt_ns": dt_ns}
    return traces


def _value(text: str) -> Any:
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def run_metadata(records: dict[str, dict[str, str]]) -> dict[str, Any]:
    """``RunTraces.metadata`` from the MCAP metadata records (layout in docs/recording.md).

    The ``run`` record's keys become top-level keys (YAML-parsed: ``dt: 0.001`` is a float);
    ``metrics`` is YAML-parsed per key; ``parameters`` (component -> YAML text) becomes ``params``;
    ``scenario`` (its ``text``) becomes ``scenario_text``; every record stays under ``mcap``.
    """
    meta: dict[str, Any] = {k: _value(v) for k, v in records.get("run", {}).items()}
    if "metrics" in records:
        meta["metrics"] = {k: _value(v) for k, v in records["metrics"].items()}
    if "parameters" in records:
        meta["params"] = {k: _value(v) for k, v in records["parameters"].items()}
    if "text" in records.get("scenario", {}):
        meta["scenario_text"] = records["scenario"]["text"]
    meta["mcap"] = {k: dict(v) for k, v in records.items() if k != "rosbag2"}
    return meta


def _dt_ns(metadata: dict[str, dict[str, str]], stamps: np.ndarray, path: Path) -> int:
    run = metadata.get("run", {})
    dt = run.get("dt")
    if dt is None and "control_rate_hz" in run:
        try:
            dt = repr(1.0 / float(run["control_rate_hz"]))
        except (ValueError, ZeroDivisionError):
            raise UserError(
                f"{path}: metadata run.control_rate_hz = {run['control_rate_hz']!r} is not a rate"
            ) from None
    if dt is not None:
        try:
            return int(round(float(dt) * 1e9))
        except ValueError:
            raise UserError(f"{path}: metadata run.dt = {dt!r} is not a number (s)") from None
    if stamps.size < 2:
        raise UserError(f"{path}: one {ports.STEP_TOPIC} message and no run.dt metadata: step unknown")
    return int(np.median(np.diff(stamps)))


def traces_frame(traces: RunTraces):
    """One pandas DataFrame of a run: index t (s), columns ``field.column`` (e.g. voltage.azimuth)."""
    import pandas as pd

    from gimbal_ws.traces import BASE_COLUMNS, JOINT_COLUMNS, LOS_COLUMNS, RATE_COLUMNS

    names = {
        "cmd_los_rate": LOS_COLUMNS, "cmd_los_angle": LOS_COLUMNS, "los_angle": LOS_COLUMNS,
        "los_rate": RATE_COLUMNS, "gyro": RATE_COLUMNS,
        "base_omega": BASE_COLUMNS, "base_omega_dot": BASE_COLUMNS, "base_linear_accel": BASE_COLUMNS,
    }  # fmt: skip
    data = {}
    for field, arr in traces.arrays().items():
        if field == "t":
            continue
        for i, col in enumerate(names.get(field, JOINT_COLUMNS)):
            data[f"{field}.{col}"] = arr[:, i]
    return pd.DataFrame(data, index=pd.Index(traces.t, name="t"))


def load_frame(path: Path | str):
    """``traces_frame(load_traces(path))``: the run as one DataFrame for notebooks."""
    return traces_frame(load_traces(path))


# -- generic flattening (export) ---------------------------------------------------------------
def flatten(msg: Any, prefix: str = "") -> dict[str, Any]:
    """A decoded message as flat ``a.b.c`` columns: stamps in seconds, JointState arrays by name."""
    out: dict[str, Any] = {}
    slots = getattr(type(msg), "__slots__", None)
    if slots is None:
        out[prefix or "value"] = msg
        return out
    if list(slots) == ["sec", "nanosec"]:
        out[prefix] = msg.sec + msg.nanosec * 1e-9
        return out
    names = getattr(msg, "name", None) if "name" in slots and "effort" in slots else None
    for slot in slots:
        key = f"{prefix}.{slot}" if prefix else slot
        value = getattr(msg, slot)
        if names is not None and slot in ("position", "velocity", "effort"):
            for joint, v in zip(names, value, strict=False):
                out[f"{key}.{joint}"] = v
        elif slot == "name" and names is not None:
            continue
        elif isinstance(value, (bytes, bytearray)):
            out[key] = value.hex()
        elif isinstance(value, (list, tuple, np.ndarray)):
            for i, item in enumerate(value):
                out.update(flatten(item, f"{key}.{i}"))
        elif hasattr(type(value), "__slots__"):
            out.update(flatten(value, key))
        else:
            out[key] = value
    return out


def load_topic_frames(path: Path | str) -> dict[str, Any]:
    """Every topic of a gimbal run as a pandas DataFrame (column ``time_s`` = log time, s)."""
    import pandas as pd

    summary = read_summary(path)
    require_gimbal_run(summary)
    rows: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for topic, t, msg in iter_decoded(summary.path):
        rows[topic].append({"time_s": t / 1e9, **flatten(msg)})
    return {topic: pd.DataFrame(r) for topic, r in rows.items()}
