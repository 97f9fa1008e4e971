"""realtime: the real-time acceptance runs, each figure read from the runs' own reports.

    python -m bench.realtime [--duration 60] [--baseline REV | --baseline-dir DIR] [--out FILE]

Runs ``gimbal-ws run scenarios/test1_S3.yaml --mode realtime --set duration=...`` (both loops) as a
user types it: with the graph the command chooses, ``--composed``, ``--process-per-node``, and
``--composed`` with one core kept busy by another process (a busy loop pinned to the last CPU,
started and ended by this bench). Per run it reads ``logs/<run>/realtime.json`` and reports the
scheduling policy, the plant's time against the simulated, overruns (% of ticks), tick lateness
and sample to command (p50/p99/max), messages not sent and lost, and the run's status; then
whether each case meets the targets (``TARGETS``: plant time within 0.1 %, overruns at most
0.5 % (2 % with a core busy), every message sent and recorded, lateness p99 at most 200 µs, status
ok; ``--process-per-node``'s targets are those of a quiet machine with the cores it needs). With a
baseline (``--baseline REV``: built as ``python -m bench`` builds it) both trees run every case,
one after the other. Not a timing of commands (``python -m bench`` does that): these are real-time
runs, so run it on a quiet machine; the figures of another session's load mean nothing.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from .commands import run_argv
from .harness import BenchError, Tree, baseline_tree, load, machine, this_tree

SCENARIO = "test1_S3"
CASES = {  # name: (the command's graph options, a core kept busy)
    "default": ((), False),
    "composed": (("--composed",), False),
    "per-node": (("--process-per-node",), False),
    "composed-busy": (("--composed",), True),
}
TARGETS = {"plant_time_pct": 0.1, "overruns_pct": 0.5, "lateness_p99_us": 200.0}
BUSY_OVERRUNS_PCT = 2.0


def busy_core(seconds: float) -> subprocess.Popen[bytes]:
    """One core kept busy by another process: a busy loop pinned to the last CPU, ending itself
    after ``seconds`` (and ended by the caller before that)."""
    cpu = max(os.sched_getaffinity(0))
    code = f"import os, time\nos.sched_setaffinity(0, {{{cpu}}})\nend = time.monotonic() + {seconds}\n"
    code += "while time.monotonic() < end:\n    pass\n"
    return subprocess.Popen([sys.executable, "-c", code], start_new_session=True)


def run_case(tree: Tree, scratch: Path, options: tuple[str, ...], busy: bool, duration: float) -> dict:
    argv = run_argv(
        tree, scratch, SCENARIO, "--mode", "realtime", "--force", "--set", f"duration={duration:g} s"
    )
    argv += list(options)
    hog = busy_core(8 * duration + 120) if busy else None
    started = time.monotonic()
    try:
        proc = subprocess.run(
            argv, capture_output=True, text=True, env=tree.env(), timeout=8 * duration + 120
        )
    finally:
        if hog is not None:
            hog.kill()
            hog.wait()
    said = [line for line in proc.stdout.splitlines() if line.startswith("real time: ")]
    runs = {}
    for report in sorted((scratch / "out" / "logs").glob("*/realtime.json")):
        runs[report.parent.name] = figures(json.loads(report.read_text()), duration)
    if not runs:
        raise BenchError(
            f"{' '.join(argv)}: no real-time report (exit {proc.returncode}): {proc.stderr[-600:]}"
        )
    return {
        "argv": argv,
        "exit": proc.returncode,
        "wall_s": time.monotonic() - started,
        "said": said,
        "runs": runs,
    }


def figures(report: dict[str, Any], duration: float) -> dict[str, Any]:
    """One run's figures from its realtime.json (gimbal_ws.graph.realtime_report)."""
    ticks = report.get("ticks") or 0
    wall = report.get("plant_wall_s")
    topics = report.get("topics", {})
    return {
        "scheduling": report.get("scheduling"),
        "plant_wall_s": wall,
        "plant_time_pct": None if wall is None else 100 * (wall - duration) / duration,
        "overruns_pct": 100 * report.get("overruns", 0) / ticks if ticks else None,
        "lateness_us": report.get("lateness_us", {}),
        "latency_us": report.get("latency_us", {}),
        "not_sent": sum(c.get("unsent", 0) for c in topics.values()),
        "lost": sum(c.get("lost", 0) for c in topics.values()),
        "status": "degraded" if report.get("degraded") else "ok",
        "problems": report.get("problems", []),
    }


def verdict(run: dict[str, Any], busy: bool) -> list[str]:
    """Where a run misses the targets, one phrase each (empty: it meets them)."""
    out = []
    if run["plant_time_pct"] is None or abs(run["plant_time_pct"]) > TARGETS["plant_time_pct"]:
        out.append(f"plant time {run['plant_wall_s']:.3f} s" if run["plant_wall_s"] else "no plant time")
    limit = BUSY_OVERRUNS_PCT if busy else TARGETS["overruns_pct"]
    if run["overruns_pct"] is None or run["overruns_pct"] > limit:
        out.append(f"overruns {run['overruns_pct']:.2f} % > {limit:g} %")
    if run["lost"] or run["not_sent"]:
        out.append(f"{run['not_sent']} not sent, {run['lost']} lost")
    p99 = run["lateness_us"].get("p99")
    if not busy and (p99 is None or p99 > TARGETS["lateness_p99_us"]):
        out.append(f"lateness p99 {p99} µs")
    if run["status"] != "ok":
        out.append("degraded")
    return out


def us(v: float | None) -> str:
    if v is None:
        return "—"
    return f"{v:.0f} µs" if v < 1000 else f"{v / 1000:.1f} ms"


def table(results: dict[str, Any]) -> str:
    rows = [
        "| tree | case | run | policy | plant s | overruns | lateness p50 / p99 / max"
        " | sample to command p50 / p99 / max | not sent | lost | status | misses |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for label, cases in results["trees"].items():
        for case, res in cases.items():
            busy = CASES[case][1]
            for run, f in res["runs"].items():
                late = " / ".join(us(f["lateness_us"].get(q)) for q in ("p50", "p99", "max"))
                lat = " / ".join(us(f["latency_us"].get(q)) for q in ("p50", "p99", "max"))
                over = "—" if f["overruns_pct"] is None else f"{f['overruns_pct']:.2f} %"
                wall = "—" if f["plant_wall_s"] is None else f"{f['plant_wall_s']:.3f}"
                misses = "; ".join(verdict(f, busy)) or "none"
                rows.append(
                    f"| {label} | {case} | {run} | {f['scheduling'] or '—'} | {wall} | {over}"
                    f" | {late} | {lat} | {f['not_sent']} | {f['lost']} | {f['status']} | {misses} |"
                )
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.realtime", description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=60.0, help="simulated s of each run (default 60)")
    p.add_argument("--baseline", metavar="REV", help="also run the cases on this revision (its own venv)")
    p.add_argument("--baseline-dir", type=Path, metavar="DIR", help="where the baseline is or is built")
    p.add_argument("--cases", default=",".join(CASES), help=f"comma-separated, of: {', '.join(CASES)}")
    p.add_argument("--out", type=Path, default=Path("bench") / "realtime.json")
    args = p.parse_args(argv)
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    unknown = [c for c in cases if c not in CASES]
    if unknown:
        p.error(f"--cases: unknown {unknown}; known: {', '.join(CASES)}")
    try:
        trees = [this_tree()]
        if args.baseline:
            trees.append(baseline_tree(args.baseline, "setup-run", args.baseline_dir))
        results: dict[str, Any] = {
            "machine": machine(),
            "duration_s": args.duration,
            "trees": {},
            "loads": {},
        }
        for tree in trees:
            key = f"{tree.label} ({tree.commit[:12]})"
            results["trees"][key] = {}
            for case in cases:
                options, busy = CASES[case]
                before = load()
                with tempfile.TemporaryDirectory(prefix="gimbal-bench-rt-") as tmp:
                    res = run_case(tree, Path(tmp), options, busy, args.duration)
                results["trees"][key][case] = res
                results["loads"][f"{key} {case}"] = [before, load()]
                print(f"{key} {case}: {' | '.join(res['said'])} (load {before[0]})", flush=True)
                args.out.write_text(json.dumps(results, indent=1))
    except BenchError as exc:
        print(f"bench.realtime: {exc}", file=sys.stderr)
        return 1
    print(table(results))
    return 0


if __name__ == "__main__":
    with contextlib.suppress(KeyboardInterrupt):
        sys.exit(main())
    sys.exit(130)
