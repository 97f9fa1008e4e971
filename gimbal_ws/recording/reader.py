"""Find recorded runs (an ``.mcap`` file, its bag directory, or a folder of bags) and read their
summaries, streaming.

Every failure a user can cause (missing path, not an MCAP, truncated file, not a gimbal run) is a
``UserError`` naming the file and what is wrong.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from gimbal_common.ros import ports
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from gimbal_ws.common.errors import UserError
from gimbal_ws.recording.yamlio import load_yaml

MAGIC = b"\x89MCAP0\r\n"


@dataclass
class TopicRow:
    name: str
    type: str
    count: int
    encoding: str


@dataclass
class RunSummary:
    path: Path
    profile: str
    library: str
    start_ns: int
    end_ns: int
    message_count: int
    chunk_count: int
    compression: list[str]
    topics: list[TopicRow] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    # the file's summary section as mcap's reader parsed it (a loader reuses it: 0.05 s a parse)
    mcap_summary: Any = field(default=None, repr=False, compare=False)

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9 if self.message_count else 0.0

    def rate_hz(self, count: int) -> float | None:
        """Mean message rate over the run (messages after the first / duration)."""
        return (count - 1) / self.duration_s if self.duration_s > 0 and count > 1 else None


def resolve_mcap(path: Path | str) -> Path:
    """The ``.mcap`` file of ``path`` (a file, or a bag directory with metadata.yaml or one .mcap).

    Anything else is a ``UserError`` saying what ``path`` holds and what to pass instead."""
    p = Path(path)
    if not p.exists():
        raise UserError(f"{p}: no such file or directory")
    if p.is_dir():
        mcaps = _bag_files(p)
        if len(mcaps) != 1:
            raise UserError(_not_one_bag(p, mcaps))
        p = mcaps[0]
        if not p.is_file():
            raise UserError(f"{p}: listed in metadata.yaml but missing")
    with p.open("rb") as f:
        if f.read(8) != MAGIC:
            raise UserError(f"{p}: not an MCAP file (bad magic); {PASS}")
    return p


# What every command reading recordings accepts (said where a path holds none).
PASS = "pass an .mcap file, a bag directory, or the output folder of run, paper or study --record"
_SHOWN = 8  # names listed in an error before "and N more"


@dataclass(frozen=True)
class Recording:
    """One recording found at a path: its name (the bag directory's, else the file's stem) and file."""

    name: str
    mcap: Path


def _bag_files(d: Path) -> list[Path]:
    """The .mcap files of a bag directory: those its metadata.yaml lists, else the .mcap files in it."""
    meta = d / "metadata.yaml"
    if meta.is_file():
        try:
            info = load_yaml(meta.read_text())["rosbag2_bagfile_information"]
            files = [d / f for f in info["relative_file_paths"]]
        except (yaml.YAMLError, KeyError, TypeError) as exc:
            raise UserError(f"{meta}: not a rosbag2 metadata file ({exc})") from None
        return [f for f in files if f.suffix == ".mcap"]
    return sorted(f for f in d.glob("*.mcap") if f.is_file())


def _is_bag(d: Path) -> bool:
    return d.is_dir() and ((d / "metadata.yaml").is_file() or any(d.glob("*.mcap")))


def _names(items: list[str]) -> str:
    more = f" and {len(items) - _SHOWN} more" if len(items) > _SHOWN else ""
    return ", ".join(items[:_SHOWN]) + more


def _not_one_bag(d: Path, mcaps: list[Path]) -> str:
    """Why directory ``d`` is not one recording, with what it holds and what to pass."""
    if len(mcaps) > 1:
        return f"{d} holds {len(mcaps)} .mcap files ({_names([m.name for m in mcaps])}): pass one of them"
    bags = sorted(c.name for c in d.iterdir() if _is_bag(c))
    if bags:
        return f"{d} holds no .mcap; it holds the bags {_names(bags)}: pass one of them"
    return _holds_nothing(d)


def _holds_nothing(d: Path) -> str:
    entries = sorted(d.iterdir())
    if not entries:
        return f"{d} is empty: no recording there; {PASS}"
    deeper = sorted(c.name for c in entries if c.is_dir() and any(_is_bag(g) for g in c.iterdir()))
    if deeper:
        if len(deeper) == 1:
            return (
                f"{d} holds no recording itself, but its folder {deeper[0]} holds bags: pass {d / deeper[0]}"
            )
        return f"{d} holds no recording itself, but its folders {_names(deeper)} hold bags: pass one of them"
    shown = _names([e.name + ("/" if e.is_dir() else "") for e in entries])
    return f"{d} holds no .mcap file and no bag directory (it holds {shown}); {PASS}"


def find_recordings(path: Path | str) -> list[Recording]:
    """Every recording at ``path``, by name: an ``.mcap`` file or a bag directory (one recording), a
    directory of ``.mcap`` files, or a folder of bag directories (what ``run``, ``paper`` and
    ``study --record`` write: one bag per run and loop, named ``<scenario>__<loop>``)."""
    p = Path(path)
    if not p.exists():
        raise UserError(f"{p}: no such file or directory")
    if p.is_file():
        name = p.parent.name if (p.parent / "metadata.yaml").is_file() else p.stem
        return [Recording(name, resolve_mcap(p))]
    if (p / "metadata.yaml").is_file():
        return [Recording(p.name, resolve_mcap(p))]
    mcaps = _bag_files(p)
    if len(mcaps) == 1:
        return [Recording(p.name, resolve_mcap(p))]
    if mcaps:
        return [Recording(m.stem, resolve_mcap(m)) for m in mcaps]
    bags = sorted(c for c in p.iterdir() if _is_bag(c))
    if not bags:
        raise UserError(_holds_nothing(p))
    return [Recording(b.name, resolve_mcap(b)) for b in bags]


def read_summary(path: Path | str) -> RunSummary:
    """Topics, counts, time range and metadata from the summary section (no message is read)."""
    p = resolve_mcap(path)
    try:
        with p.open("rb") as f:
            reader = make_reader(f)
            header = reader.get_header()
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                raise UserError(f"{p}: MCAP has no summary/statistics (was the writer killed?)")
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    except UserError:
        raise
    except (McapError, EOFError, ValueError, OSError) as exc:
        raise UserError(
            f"{p}: truncated or corrupt MCAP ({type(exc).__name__}: {exc}); an interrupted recording "
            "is readable up to its last chunk by a streaming reader"
        ) from None
    stats = summary.statistics
    topics = []
    for cid, channel in sorted(summary.channels.items()):
        schema = summary.schemas.get(channel.schema_id)
        topics.append(
            TopicRow(
                channel.topic,
                schema.name if schema else "",
                int(stats.channel_message_counts.get(cid, 0)),
                channel.message_encoding,
            )
        )
    return RunSummary(
        path=p,
        profile=header.profile,
        library=header.library,
        start_ns=stats.message_start_time,
        end_ns=stats.message_end_time,
        message_count=stats.message_count,
        chunk_count=stats.chunk_count,
        compression=sorted({c.compression or "none" for c in summary.chunk_indexes}),
        topics=topics,
        metadata=metadata,
        mcap_summary=summary,
    )


def _no_step(summary: RunSummary, has_step_channel: bool) -> str:
    """Why a recording holds no step, from what its metadata says was planned, and which topics do
    carry messages (its channels are only what was set up, not what was recorded)."""
    carried = [f"{t.name} ({t.count})" for t in summary.topics if t.count]
    with_messages = f"messages only on {_names(carried)}" if carried else "no message at all"
    run = summary.metadata.get("run", {})
    if has_step_channel and run.get("n_steps"):
        planned = f"{run['n_steps']} steps planned"
        if run.get("duration_s"):
            planned += f", {_seconds(run['duration_s'])} s"
        return f"holds no step: the run was stopped before its first step ({planned}; {with_messages})"
    return f"not a gimbal run: no {ports.STEP_TOPIC} messages ({with_messages})"


def _seconds(text: str) -> str:
    try:
        return f"{float(text):g}"
    except ValueError:
        return text


def require_gimbal_run(summary: RunSummary) -> None:
    """A ``UserError`` unless the file is a ros2/cdr recording holding the gimbal's step topic."""
    if summary.profile != "ros2":
        raise UserError(f"{summary.path}: MCAP profile is {summary.profile!r}, expected 'ros2'")
    names = {t.name: t for t in summary.topics}
    step = names.get(ports.STEP_TOPIC)
    if step is None or step.count == 0:
        raise UserError(f"{summary.path}: {_no_step(summary, step is not None)}")
    for name, row in names.items():
        expected = ports.RECORDED.get(name)
        if expected and row.type != expected:
            raise UserError(f"{summary.path}: topic {name} has type {row.type}, expected {expected}")


def iter_decoded(path: Path, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, Any]]:
    """``(topic, log_time_ns, message)`` in log-time order, decoded with the file's own schemas."""
    try:
        with path.open("rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _schema, channel, message, decoded in reader.iter_decoded_messages(
                topics=list(topics) if topics is not None else None
            ):
                yield channel.topic, message.log_time, decoded
    except (McapError, EOFError, ValueError) as exc:
        raise UserError(f"{path}: cannot decode messages ({type(exc).__name__}: {exc})") from None
