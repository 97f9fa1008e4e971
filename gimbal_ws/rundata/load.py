"""Load a recorded run back: ``load_traces`` (numpy, ``RunTraces``) and pandas helpers for notebooks;
``load_runs`` / ``load_frames`` load every recording of a folder (what ``run`` or ``paper`` writes), by name.

Row k of the traces is control step k, found from each message's header stamp
(k = round((stamp - t_0) / dt), t_0 = the first ``/gimbal/joint_states`` stamp, dt from the ``run``
metadata or else the median stamp spacing of that topic). Per-joint voltage messages are merged
by joint name. Messages stamped beyond the plant's last step (the base-motion node runs one step
ahead, the gyro publishes y_{k+1}) are dropped.
"""

from __future__ import annotations

import operator
import struct
from collections import defaultdict
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from gimbal_common.ros import ports, wire
from gimbal_common.ros.ports import RECORDED as TOPICS
from gimbal_common.timebase import NS_PER_S, period_ns
from mcap.exceptions import McapError
from mcap.reader import SeekingReader, make_reader
from mcap_ros2.decoder import DecoderFactory

from gimbal_ws.common.errors import UserError
from gimbal_ws.recording import bulk
from gimbal_ws.recording.fastdecode import (
    has_chunk_index,
    indexed_per_message,
    iter_channel_blocks,
    iter_chunk_messages,
    sorted_distinct,
)
from gimbal_ws.recording.reader import (
    find_recordings,
    iter_decoded,
    load_yaml,
    read_summary,
    require_gimbal_run,
)
from gimbal_ws.rundata import layout as schema
from gimbal_ws.rundata.extent import extent_of
from gimbal_ws.rundata.layout import STEP_TOPIC
from gimbal_ws.rundata.traces import RunTraces


def _stamp_ns(msg: Any) -> int:
    t = msg.clock if hasattr(msg, "clock") else msg.header.stamp
    return int(t.sec) * NS_PER_S + int(t.nanosec)


@cache
def _getters(type_name: str) -> tuple[Callable[[Any], float], ...] | None:
    """Readers, from a decoded message, of the values ``wire``'s reader of a stamped type returns."""
    shape = wire.STAMPED.get(type_name)
    return None if shape is None else tuple(operator.attrgetter(path) for path in shape.read)


def _normalize(type_name: str, msg: Any) -> tuple:
    """A generically decoded message of ``type_name`` as the tuple ``gimbal_common.ros.wire`` reads
    for it (its shapes: ``wire.STAMPED``, ``wire.JOINT_ARRAYS``); (stamp,) for any other type."""
    s = _stamp_ns(msg)
    if type_name == wire.JOINT_STATE_TYPE:
        return (s, list(msg.name), *(tuple(getattr(msg, a)) for a in wire.JOINT_ARRAYS))
    getters = _getters(type_name)
    return (s,) if getters is None else (s, *(get(msg) for get in getters))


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
                    values = _normalize(schema.name if schema is not None else "", decode(data))
                yield channel.topic, log_time, values
    except (McapError, EOFError, ValueError, struct.error) as exc:
        raise UserError(f"{path}: cannot decode messages ({type(exc).__name__}: {exc})") from None


@dataclass
class _Block:
    """Messages of one topic: stamps, log times, file order, and each slot's values (keys as in
    ``gimbal_ws.recording.bulk.Layout.slots``)."""

    stamps: np.ndarray
    logs: np.ndarray
    order: np.ndarray
    values: dict[Any, np.ndarray]


def _tuple_slots(type_name: str, values: tuple) -> dict[Any, float]:
    """The slots of a message as ``gimbal_common.ros.wire`` reads it (or ``_normalize`` gives it)."""
    if type_name == wire.JOINT_STATE_TYPE:
        _, names, *arrays = values
        out = {}
        for a, arr in zip(wire.JOINT_ARRAYS, arrays, strict=True):
            out.update(((a, name), v) for name, v in zip(names, arr, strict=False))
        return out
    shape = wire.STAMPED.get(type_name)
    if shape is not None:  # the values from shape.first on (Imu's reader returns angular_velocity only)
        return {shape.first + i: v for i, v in enumerate(values[1:])}
    return {}


_MAX_LAYOUTS = 8  # per channel (e.g. one per controller on /gimbal/motor/voltage)


def _one_by_one(type_name: str, items: list[tuple[int, int, tuple]]) -> Iterator[_Block]:
    """Blocks from messages decoded one at a time ((log time, order, wire tuple) each), one per set
    of slots carried (e.g. per joint of a per-channel controller's voltage)."""
    by_keys: dict[tuple, list[tuple[tuple[int, int, tuple], dict[Any, float]]]] = defaultdict(list)
    for item in items:
        slots = _tuple_slots(type_name, item[2])
        by_keys[tuple(slots)].append((item, slots))
    for keys, group in by_keys.items():
        yield _Block(
            np.array([it[2][0] for it, _ in group], dtype=np.int64),
            np.array([it[0] for it, _ in group], dtype=np.int64),
            np.array([it[1] for it, _ in group], dtype=np.int64),
            {k: np.array([sl[k] for _, sl in group], dtype=float) for k in keys},
        )


def _layout_checked(type_name: str, row: np.ndarray) -> bulk.Layout | None:
    """The bulk layout of a message, if decoding it that way gives what ``wire`` reads."""
    data = row.tobytes()
    layout = bulk.layout_of(type_name, data)
    fast = wire.READERS.get(type_name)
    if layout is None or fast is None:
        return None
    try:
        expected = _tuple_slots(type_name, fast(data))
    except wire.WireError:
        return None
    stamps, got = layout.decode(row[None, :])
    same = all(np.array_equal(got[k], [v], equal_nan=True) for k, v in expected.items() if k in got)
    return layout if same and int(stamps[0]) == fast(data)[0] else None


def _channel_blocks(
    summary: Any, channel: Any, logs: np.ndarray, order: np.ndarray, rows: np.ndarray
) -> Iterator[tuple[str, _Block]]:
    """A channel's messages of one length: each layout's decoded together, the rest one by one."""
    schema = summary.schemas.get(channel.schema_id)
    type_name = schema.name if schema is not None else ""
    left = np.ones(rows.shape[0], dtype=bool)
    for _ in range(_MAX_LAYOUTS):
        if not left.any() or channel.message_encoding != "cdr":
            break
        layout = _layout_checked(type_name, rows[np.argmax(left)])
        if layout is None:
            break
        mine = left & layout.matches(rows)
        if mine.all():  # (the usual case: no copy of the rows)
            stamps, values = layout.decode(rows)
            yield channel.topic, _Block(stamps, logs, order, values)
        else:
            stamps, values = layout.decode(rows[mine])
            yield channel.topic, _Block(stamps, logs[mine], order[mine], values)
        left &= ~mine
    if left.any():
        items = [
            (int(lt), int(o), _decode_one(summary, channel, r.tobytes()))
            for lt, o, r in zip(logs[left], order[left], rows[left], strict=True)
        ]
        for block in _one_by_one(type_name, items):
            yield channel.topic, block


def _joined(parts: tuple[np.ndarray, ...]) -> np.ndarray:
    """``np.concatenate(parts)``, without a copy of a single part."""
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def _blocks(path: Path, topics: list[str], known: Any = None) -> Iterator[tuple[str, _Block]]:
    """Every message of ``topics`` as blocks: a channel's messages of one layout decoded together
    (``gimbal_ws.recording.bulk``), anything else one by one (``iter_normalized``). ``known``: the
    file's MCAP summary, already read (``RunSummary.mcap_summary``)."""
    try:
        with path.open("rb") as f:
            reader = make_reader(f)
            if known is not None and isinstance(reader, SeekingReader):
                reader._summary = known  # noqa: SLF001 - what its get_summary caches (mcap is pinned)
            summary = reader.get_summary()
            fast_file = summary is not None and indexed_per_message(reader)
            if fast_file:
                wanted = {cid for cid, c in summary.channels.items() if c.topic in topics}
                grouped: dict[tuple[int, int], list[tuple[np.ndarray, ...]]] = defaultdict(list)
                for cid, logs, order, rows in iter_channel_blocks(reader, wanted):
                    grouped[(cid, rows.shape[1])].append((logs, order, rows))
                for (cid, _length), parts in grouped.items():
                    logs, order, rows = (_joined(x) for x in zip(*parts, strict=True))
                    yield from _channel_blocks(summary, summary.channels[cid], logs, order, rows)
    except (McapError, EOFError, ValueError, struct.error) as exc:
        raise UserError(f"{path}: cannot decode messages ({type(exc).__name__}: {exc})") from None
    if not fast_file:
        per_topic: dict[str, list[tuple[int, int, tuple]]] = defaultdict(list)
        for i, (topic, log_time, values) in enumerate(iter_normalized(path, topics)):
            per_topic[topic].append((log_time, i, values))
        channels = summary.channels.values() if summary is not None else ()
        types = {
            c.topic: summary.schemas[c.schema_id].name for c in channels if c.schema_id in summary.schemas
        }
        for topic, items in per_topic.items():
            for block in _one_by_one(types.get(topic, TOPICS.get(topic, "")), items):
                yield topic, block


_GENERIC = DecoderFactory()


def _decode_one(summary: Any, channel: Any, data: bytes) -> tuple:
    """One message as the tuple ``wire`` reads (its reader, else the generic decoder)."""
    schema = summary.schemas.get(channel.schema_id)
    fast = wire.READERS.get(schema.name) if schema is not None else None
    if fast is not None and channel.message_encoding == "cdr":
        try:
            return fast(data)
        except wire.WireError:
            pass
    decode = _GENERIC.decoder_for(channel.message_encoding, schema)
    if decode is None:
        raise ValueError(f"no decoder for {channel.message_encoding} {channel.topic}")
    return _normalize(schema.name if schema is not None else "", decode(data))


def one_recording(path: Path | str, reader: str, for_all: str) -> Path:
    """The one recording at ``path`` (an .mcap file, a bag directory, or a folder holding one bag);
    for a folder of several, a ``UserError`` naming them and ``for_all``, the call that reads them all."""
    found = find_recordings(path)
    if len(found) > 1:
        names = ", ".join(r.name for r in found)
        raise UserError(
            f"{path} holds {len(found)} recordings ({names}); {reader} reads one: pass one of them, "
            f"or {for_all}({str(path)!r}) for all, by name"
        )
    return found[0].mcap


def load_runs(path: Path | str) -> dict[str, RunTraces]:
    """Every recording at ``path`` (a folder of bags as ``run``/``paper``/``study --record`` write it,
    a bag directory or an .mcap file) as ``RunTraces``, by name (``test1_S1__cascade``)."""
    return {r.name: load_traces(r.mcap) for r in find_recordings(path)}


def load_traces(path: Path | str) -> RunTraces:
    """Decode a recorded gimbal run into ``RunTraces`` (one row per control step), every field
    where ``gimbal_ws.rundata.layout`` says it is recorded. ``path``: an .mcap file, its bag
    directory, or a folder holding one bag (``load_runs`` reads a folder of several)."""
    summary = read_summary(one_recording(path, "load_traces", "load_runs"))
    require_gimbal_run(summary)
    traced = set(schema.traced_topics())
    present = [t.name for t in summary.topics if t.name in traced]
    per_topic: dict[str, list[_Block]] = defaultdict(list)
    for topic, block in _blocks(summary.path, present, summary.mcap_summary):
        per_topic[topic].append(block)
    step = per_topic.get(STEP_TOPIC, [])
    stamps = sorted_distinct(np.concatenate([b.stamps for b in step])) if step else np.zeros(0, np.int64)
    if stamps.size == 0:
        raise UserError(f"{summary.path}: no {STEP_TOPIC} message could be read")
    dt_ns = _dt_ns(summary.metadata, stamps, summary.path)
    t0 = int(stamps[0])
    n = int(round((int(stamps[-1]) - t0) / dt_ns)) + 1
    traces = RunTraces.empty(n)
    traces.t = t0 / 1e9 + np.arange(n) * (dt_ns / 1e9)  # t_k = k dt, as the engine steps it
    for field in schema.FIELDS:
        if field.source is None:
            continue
        src = field.source
        parts = []
        for block in per_topic.get(src.topic, []):
            for col, key in enumerate(src.keys):
                key = key if src.array is None else (src.array, key)
                if key in block.values:
                    v = block.values[key]
                    parts.append((block.logs, block.order, block.stamps, np.full(v.shape, col), v))
        if not parts:
            continue
        logs, order, st, cols, vals = (np.concatenate(x) for x in zip(*parts, strict=True))
        # Log-time order (file order breaks ties, as mcap's ordered reader does): of two messages
        # for the same cell, the later one wins.
        idx = np.lexsort((order, logs))
        k = np.rint((st[idx] - t0) / dt_ns).astype(np.int64)
        keep = (k >= 0) & (k < n)
        getattr(traces, field.name)[k[keep], cols[idx][keep]] = vals[idx][keep]
    traces.metadata = run_metadata(summary.metadata)
    # Which traced topics the bag has (a `gimbal-ws record` of a few topics lacks the others: metrics
    # of a topic not recorded are NaN, not "missing for the whole run").
    # ``extent``: the steps recorded against those planned (a run cut short says so: rundata.extent).
    traces.metadata["source"] = {
        "path": str(summary.path),
        "dt_ns": dt_ns,
        "topics": present,
        "extent": extent_of(summary),
    }
    return traces


def _value(text: str) -> Any:
    try:
        return load_yaml(text)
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
            return period_ns(float(run["control_rate_hz"]))
        except (ValueError, ZeroDivisionError, OverflowError):
            raise UserError(
                f"{path}: metadata run.control_rate_hz = {run['control_rate_hz']!r} is not a rate"
            ) from None
    if dt is not None:
        try:
            return round(float(dt) * NS_PER_S)
        except ValueError:
            raise UserError(f"{path}: metadata run.dt = {dt!r} is not a number (s)") from None
    if stamps.size < 2:
        raise UserError(f"{path}: one {ports.STEP_TOPIC} message and no run.dt metadata: step unknown")
    return int(np.median(np.diff(stamps)))


def traces_frame(traces: RunTraces):
    """One pandas DataFrame of a run: index t (s), columns ``field.column`` (e.g. voltage.azimuth)."""
    import pandas as pd

    data = {}
    for field, arr in traces.arrays().items():
        for i, col in enumerate(schema.FIELD[field].columns):
            data[f"{field}.{col}"] = arr[:, i]
    return pd.DataFrame(data, index=pd.Index(traces.t, name="t"))


def load_frame(path: Path | str):
    """``traces_frame(load_traces(path))``: the run as one DataFrame for notebooks."""
    return traces_frame(load_traces(one_recording(path, "load_frame", "load_frames")))


def load_frames(path: Path | str) -> dict[str, Any]:
    """Every recording at ``path`` as one DataFrame each, by name (as ``load_runs``)."""
    return {name: traces_frame(traces) for name, traces in load_runs(path).items()}


# -- any message as columns (export) ---------------------------------------------------------------
def message_columns(msg: Any, prefix: str = "") -> dict[str, Any]:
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
                out.update(message_columns(item, f"{key}.{i}"))
        elif hasattr(type(value), "__slots__"):
            out.update(message_columns(value, key))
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
        rows[topic].append({"time_s": t / 1e9, **message_columns(msg)})
    return {topic: pd.DataFrame(r) for topic, r in rows.items()}
