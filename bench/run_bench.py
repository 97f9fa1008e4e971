"""Benchmarks of the simulator (issue 8): graph against the in-process engine, executors, hop latency,
cost against control rate and recorded topics, memory per node, realtime jitter, profiles.

Every figure is measured in this one run, on this machine, and compared against a baseline measured
in the same run (the engine's real-time factor, SingleThreadedExecutor's figures). The machine is
shared: each measurement carries the load average when it started; repeated ones report the median.

One file per benchmark, ``bench/bench_<section>.py`` (``run(a)`` measures, ``lines(results)`` gives
its rows of the table), over the common harness ``bench/harness.py``; ``bench/speed.py`` is issue
16's; this file is the driver: sections, sizes, results.json and the table.

    python bench/run_bench.py --out bench/results.json            # make bench
    python bench/run_bench.py --quick --sections engine,recorder  # seconds (the smoke test)
    python bench/run_bench.py --paper                             # also time `gimbal-ws paper`
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_engine  # noqa: E402 - bench/bench_*.py: one file per benchmark
import bench_graph  # noqa: E402
import bench_hop  # noqa: E402
import bench_paper  # noqa: E402
import bench_profile  # noqa: E402
import bench_rates  # noqa: E402
import bench_realtime  # noqa: E402
import bench_recorder  # noqa: E402
import speed  # noqa: E402 - bench/speed.py
from harness import BENCH, SCENARIO, load, machine  # noqa: E402 - bench/harness.py
from tables import format_table  # noqa: E402 - bench/tables.py

SECTIONS = ("engine", "graph", "rates", "hop", "recorder", "realtime", "profile", "speed")
RATES = (250.0, 500.0, 1000.0, 2000.0, 4000.0)


def table(r: dict[str, Any]) -> str:
    """The short plain-text summary ``make bench`` prints: each benchmark's rows, in this order."""
    lines = [
        f"machine: {r['machine']['cpu']}, {r['machine']['cores']} cores,"
        f" load {r['machine']['loadavg_at_start']}"
    ]
    failed = {k: v["error"] for k, v in r.items() if isinstance(v, dict) and "error" in v}
    lines += [f"{name + ' FAILED':34s} {err[:200]}" for name, err in failed.items()]
    r = {k: v for k, v in r.items() if k not in failed}
    for rows in (
        bench_engine.lines,
        bench_graph.lines,
        bench_rates.lines,
        bench_hop.lines,
        bench_recorder.lines,
        bench_graph.memory_lines,
        bench_realtime.lines,
        bench_paper.lines,
    ):
        lines += rows(r)
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=BENCH / "results.json")
    parser.add_argument(
        "--sections", default=",".join(SECTIONS), help=f"comma-separated subset of {SECTIONS}"
    )
    parser.add_argument("--quick", action="store_true", help="tiny configuration (smoke test)")
    parser.add_argument(
        "--paper", action="store_true", help="also time `gimbal-ws paper` end to end (minutes)"
    )
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--baseline", default=speed.BASELINE, help="speed: the commit to compare against")
    a = parser.parse_args(argv)
    sections = [s for s in a.sections.split(",") if s]
    unknown = set(sections) - set(SECTIONS)
    if unknown:
        parser.error(f"unknown sections {sorted(unknown)}; choose from {SECTIONS}")
    if a.quick:
        a.repeats = 1
    a.engine_duration = 0.2 if a.quick else 10.0
    a.graph_duration = 0.2 if a.quick else 2.0
    a.rate_duration = 0.1 if a.quick else 0.5
    a.rates = (250.0, 1000.0) if a.quick else RATES
    a.hop_n = 200 if a.quick else 2000
    a.rec_topics = (1, 11) if a.quick else (1, 4, 11)
    a.rec_n = 200 if a.quick else 2000
    a.rt_duration = 1.0 if a.quick else 3.0
    a.profile_duration = 1.0 if a.quick else 3.0

    results: dict[str, Any] = {
        "scenario": SCENARIO.name,
        "loop": "cascade",
        "quick": a.quick,
        "repeats": a.repeats,
        "machine": machine(),
    }
    t_start = time.perf_counter()
    runners: dict[str, Callable[[], dict[str, Any]]] = {
        "engine": lambda: bench_engine.run(a),
        "graph": lambda: bench_graph.run(a, results.setdefault("memory", {})),
        "rates": lambda: bench_rates.run(a),
        "hop": lambda: bench_hop.run(a),
        "recorder": lambda: bench_recorder.run(a),
        "realtime": lambda: bench_realtime.run(a),
        "profile": lambda: bench_profile.run(a),
        "speed": lambda: speed.bench_speed(a.quick, a.baseline, paper=not a.quick),
    }
    for name in SECTIONS:
        if name in sections:
            print(f"[{name}]", flush=True)
            try:
                results[name] = runners[name]()
            except Exception as exc:  # one failed section (a broken tree, a busy machine) is reported
                print(f"  {name} failed: {exc}", flush=True)
                results[name] = {"error": f"{type(exc).__name__}: {exc}"[:2000]}
    if a.paper:
        print("[paper]", flush=True)
        results["paper"] = bench_paper.run(a)
    graph_ok = "error" not in results.get("graph", {"error": 1})
    if bench_engine.engine_rtf(results) and graph_ok:
        results["ratios"] = bench_graph.ratios(results)
    results["bench_wall_s"] = time.perf_counter() - t_start
    results["loadavg_at_end"] = load()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(results, indent=1) + "\n")
    print(table(results))
    if "speed" in results and "error" not in results["speed"]:
        header = ["issue 16 target", *speed.TABLE_HEADER[1:]]
        print(format_table(header, speed.table(results["speed"])))
        print("\n".join(speed.stage_lines(results["speed"])))
    print(f"written {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
