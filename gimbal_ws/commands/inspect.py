"""``gimbal-ws inspect FILE.mcap|BAGDIR|FOLDER [--json]``: topics, types, counts, rates, duration,
metadata, metrics.

A folder of bags (what ``run``, ``paper`` and ``study --record`` write) is listed bag by bag: each
one's size, duration and metrics (``--json``: a list of the per-bag reports, each with its ``name``).

The topic table comes from the MCAP summary (statistics, channels, metadata index): no message is
read for it, so it is instant and flat in memory on any file size. The metrics need the traces,
which are decoded (streaming, arrays only); ``--no-metrics`` skips that on very large files.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from typing import TYPE_CHECKING, Any

from gimbal_ws.commands import options as opt

if TYPE_CHECKING:
    from gimbal_ws.recording.reader import RunSummary
    from gimbal_ws.rundata.extent import Extent

HELP = "show a recorded run: topics, types, counts, rates, duration, metadata and metrics"
# Metrics decode every message (~25 µs each) into arrays that grow with the run: above this size
# inspect stays a summary-only, flat-memory listing unless --metrics asks for them.
METRICS_MAX_BYTES = 256 << 20
SKIPPED_EXIT = 1  # a folder shown, but some of its recordings skipped (each named, with why)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    opt.add_recordings(parser, "a recorded run, or the folder of a run's bags")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    parser.add_argument("--no-metrics", action="store_true", help="skip decoding messages for metrics")
    parser.add_argument(
        "--metrics", action="store_true", help=f"compute metrics even above {METRICS_MAX_BYTES >> 20} MiB"
    )


# Metrics that judge the end of the whole run (its settling, its last window, its second half): of a
# run cut short they would judge the cut instead, so they are withheld (None). The others (overshoot,
# rise time, RMS error, peaks, seconds at a limit) are kept, as of the recorded part.
WHOLE_RUN_METRICS = ("settling_time_s", "steady_state_error", "los_jitter_urad")


def compute_metrics(path: Any) -> tuple[list[dict] | None, str | None]:
    """Metrics from ``gimbal_ws.analysis.metrics.compute_metrics`` or a note saying why there are none;
    of a run cut short, those of the recorded part, with the note saying so."""
    try:
        metrics = importlib.import_module("gimbal_ws.analysis.metrics")
    except ModuleNotFoundError as exc:
        if exc.name == "gimbal_ws.analysis.metrics":
            return None, "metrics unavailable: gimbal_ws.analysis.metrics is not part of this version"
        raise
    from gimbal_ws.rundata.load import load_traces

    traces = load_traces(path)
    rows = list(metrics.compute_metrics(traces))
    extent: Extent = traces.metadata["source"]["extent"]
    if not extent.cut_short:
        return rows, None
    for row in rows:
        row.update(dict.fromkeys(WHOLE_RUN_METRICS))
    return rows, (
        f"metrics of the recorded part only ({extent.recorded_s:.6g} of {extent.duration:g} s); "
        f"withheld: {', '.join(WHOLE_RUN_METRICS)} (they judge the end of the whole run)"
    )


def report(summary: RunSummary, metrics: list[dict] | None, note: str | None) -> dict[str, Any]:
    from gimbal_ws.rundata.extent import extent_of

    extent = extent_of(summary)
    return {
        "file": str(summary.path),
        "cut_short": extent.line() or None,
        "extent": extent.as_dict(),
        "profile": summary.profile,
        "library": summary.library,
        "start_s": summary.start_ns / 1e9,
        "end_s": summary.end_ns / 1e9,
        "duration_s": summary.duration_s,
        "message_count": summary.message_count,
        "chunk_count": summary.chunk_count,
        "compression": summary.compression,
        "topics": [
            {"topic": t.name, "type": t.type, "count": t.count, "rate_hz": summary.rate_hz(t.count)}
            for t in summary.topics
        ],
        "metadata": summary.metadata,
        "metrics": metrics,
        "metrics_note": note,
    }


def _text(rep: dict[str, Any]) -> str:
    lines = [f"file        {rep['file']}"]
    if rep["cut_short"]:
        lines.append(f"run         {rep['cut_short']} (the run was stopped before its end)")
    lines += [
        f"duration    {rep['duration_s']:.6g} s  ({rep['start_s']:.6g} .. {rep['end_s']:.6g} s)",
        f"messages    {rep['message_count']} in {rep['chunk_count']} chunks "
        f"({', '.join(rep['compression'])})",
        "",
    ]
    w = max([len(t["topic"]) for t in rep["topics"]] + [5])
    wt = max([len(t["type"]) for t in rep["topics"]] + [4])
    lines.append(f"{'topic':<{w}}  {'type':<{wt}}  {'count':>8}  {'rate (Hz)':>10}")
    for t in rep["topics"]:
        rate = "" if t["rate_hz"] is None else f"{t['rate_hz']:.1f}"
        lines.append(f"{t['topic']:<{w}}  {t['type']:<{wt}}  {t['count']:>8}  {rate:>10}")
    lines.append("")
    lines.append("metadata")
    for name, data in rep["metadata"].items():
        if name == "rosbag2":
            lines.append(f"  {name}: serialized bag info ({', '.join(sorted(data))})")
            continue
        for key, value in data.items():
            shown = value if "\n" not in value.strip() else f"<{value.count(chr(10)) + 1} lines>"
            lines.append(f"  {name}.{key}: {shown.strip()}")
    lines.append("")
    if rep["metrics"] is None:
        lines.append(rep["metrics_note"] or "metrics: not computed")
    else:
        lines.append(rep["metrics_note"] or "metrics")
        for m in rep["metrics"]:
            lines.append("  " + ", ".join(f"{k}={_fmt(v)}" for k, v in m.items()))
    return "\n".join(lines)


def _fmt(v: Any) -> str:
    """A metric's value: None (withheld of a run cut short, or not recorded) as a dash."""
    return "—" if v is None else f"{v:.4g}" if isinstance(v, float) else str(v)


def _metrics_for(summary: RunSummary, args: argparse.Namespace) -> tuple[list[dict] | None, str | None]:
    size = summary.path.stat().st_size
    if args.no_metrics:
        return None, "metrics: skipped (--no-metrics)"
    if size > METRICS_MAX_BYTES and not args.metrics:
        return None, (
            f"metrics: skipped: the file is {size >> 20} MiB and metrics decode every message; "
            "pass --metrics to compute them"
        )
    return compute_metrics(summary.path)


_LISTED = ("overshoot_pct", "rise_time_s", "settling_time_s", "steady_state_error", "rms_error")


def _listing(folder: str, reps: list[dict[str, Any]], skipped: list[tuple[str, str]]) -> str:
    """A folder's bags, one block each: name, duration, messages, file, and the step-response
    metrics of each channel (the bag's own ``inspect`` shows them all); then the bags skipped."""
    shown = (
        f"{len(reps)} recordings" if not skipped else f"{len(reps)} of {len(reps) + len(skipped)} recordings"
    )
    lines = [f"{folder}: {shown} (inspect one for its topics, metadata and every metric)"]
    for rep in reps:
        cut = f", {rep['cut_short']}" if rep["cut_short"] else ""
        lines += ["", f"{rep['name']}  ({rep['duration_s']:.6g} s, {rep['message_count']} messages{cut})"]
        lines.append(f"  {rep['file']}")
        if rep["metrics"] is None:
            lines.append("  " + (rep["metrics_note"] or "metrics: not computed"))
            continue
        if rep["metrics_note"]:
            lines.append(f"  {rep['metrics_note']}")
        lines.append("  " + f"{'channel':10}" + "".join(f"{k:>20}" for k in (*_LISTED, "unit")))
        for m in rep["metrics"]:
            cells = "".join(f"{_fmt(m.get(k)):>20}" for k in (*_LISTED, "unit"))
            lines.append(f"  {m.get('channel', ''):10}{cells}")
    if skipped:
        lines += ["", f"skipped {len(skipped)}:"] + [f"  {name}: {why}" for name, why in skipped]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from gimbal_ws.common.errors import UserError
    from gimbal_ws.recording.reader import find_recordings, read_summary, require_gimbal_run

    found = find_recordings(args.file)
    reps: list[dict[str, Any]] = []
    skipped: list[tuple[str, str]] = []  # (name, why) of the bags of a folder that cannot be shown
    for rec in found:
        try:
            summary = read_summary(rec.mcap)
            require_gimbal_run(summary)
            reps.append({"name": rec.name, **report(summary, *_metrics_for(summary, args))})
        except UserError as exc:
            if len(found) == 1:
                raise
            skipped.append((rec.name, str(exc)))
    if not reps:
        raise UserError(
            f"{args.file}: none of its {len(found)} recordings can be shown:\n"
            + "\n".join(f"  {name}: {why}" for name, why in skipped)
        )
    if len(found) == 1:
        print(json.dumps(reps[0], indent=2, default=float) if args.json else _text(reps[0]))
    elif args.json:
        print(json.dumps(reps, indent=2, default=float))
        for name, why in skipped:
            print(f"gimbal-ws inspect: skipped {name}: {why}", file=sys.stderr)
    else:
        print(_listing(args.file, reps, skipped))
    return SKIPPED_EXIT if skipped else 0
