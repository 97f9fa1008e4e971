"""The lockstep soak: many short graph runs of this checkout under load, counting the runs that stall.

    python -m bench.soak [--runs N] [--kinds composed,per-node] [--busy N] [--duration D] [--out FILE]

Each run is one whole ``gimbal-ws run scenarios/test1_S1.yaml --loop both`` (two graphs, one after
the other) in lockstep, started as a user starts it, while ``--busy`` other processes each keep a
core busy (the load a shared machine or CI gives). A run is ``ok`` (exit 0), a ``stall`` (the
command failed and a node said where its step stopped: the lockstep stall report), a ``hang`` (the
command outlived its bound and was killed) or ``failed`` (any other failure). Every run that is
not ok keeps its output's tail in the results, so a stall's report (what each node last saw) is
there to read after the run's files are gone. ``make soak`` runs it and writes bench/soak.json.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

from .harness import BenchError, machine, run_timed, this_tree

STALL_REPORT = "stopped at step"  # gimbal_ws.graph.stall_report.STALL_REPORT, as the command prints it
KINDS = {"composed": ("--composed",), "per-node": ("--process-per-node",)}
RUN_BOUND_S = 180.0  # a run of 1 s simulated that takes this long is a hang


def _spin(owner: int) -> None:
    """A busy core: the load. Ended by the soak, and ends itself once its owner is gone (a soak
    killed by a signal leaves no spinner behind)."""
    while os.getppid() == owner:
        for _ in range(1_000_000):
            pass


def classify(code: int, output: str, timed_out: bool) -> str:
    """What one run's end says: ok, stall, hang or failed."""
    if timed_out:
        return "hang"
    if code == 0:
        return "ok"
    return "stall" if STALL_REPORT in output else "failed"


def soak(
    runs: int, kinds: list[str], busy: int, duration: str, log: Any = print, save: Any = lambda r: None
) -> dict[str, Any]:
    """The soak's results; ``save(results)`` is called after every tenth run and at the end, so an
    interrupted soak keeps what it measured."""
    tree = this_tree()
    spinners = [multiprocessing.Process(target=_spin, args=(os.getpid(),), daemon=True) for _ in range(busy)]
    for p in spinners:
        p.start()
    results: dict[str, Any] = {"runs_per_kind": runs, "busy_cores": busy, "duration": duration}
    results |= {"machine": machine(), "commit": tree.commit}
    try:
        with tempfile.TemporaryDirectory(prefix="gimbal-soak-") as scratch:
            for kind in kinds:
                counts: Counter[str] = Counter()
                problems: list[dict[str, Any]] = []
                walls: list[float] = []
                t0 = time.perf_counter()
                for i in range(runs):
                    argv = [
                        str(tree.cli), "run", str(tree.root / "scenarios" / "test1_S1.yaml"),
                        "--loop", "both", "--jobs", "1", "--no-progress", "--force",
                        "--out", str(Path(scratch) / kind), "--set", f"duration={duration}", *KINDS[kind],
                    ]  # fmt: skip
                    sample = run_timed(argv, tree.env(), tree.root, RUN_BOUND_S)
                    timed_out = sample.wall_s >= RUN_BOUND_S
                    output = sample.stdout + sample.stderr
                    verdict = classify(sample.code, output, timed_out)
                    counts[verdict] += 1
                    walls.append(sample.wall_s)
                    if verdict != "ok":
                        problems.append(
                            {"run": i, "verdict": verdict, "code": sample.code, "tail": output[-3000:]}
                        )
                    if (i + 1) % 10 == 0 or verdict != "ok" or i + 1 == runs:
                        load = os.getloadavg()[0]
                        log(f"soak {kind}: {i + 1}/{runs} runs, {dict(counts)}, load {load:.1f}")
                        ordered = sorted(walls)
                        results[kind] = {
                            "runs": i + 1,
                            "graphs": 2 * (i + 1),
                            **{v: counts.get(v, 0) for v in ("ok", "stall", "hang", "failed")},
                            "wall_s_total": time.perf_counter() - t0,
                            "wall_s_per_run_median": ordered[len(ordered) // 2],
                            "load_average_1min": load,
                            "problems": problems,
                        }
                        save(results)
    finally:
        for p in spinners:
            p.terminate()
        for p in spinners:
            p.join(timeout=5)
    return results


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.soak", description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=250, help="runs per graph kind, two graphs each (default 250)")
    p.add_argument("--kinds", default="composed,per-node", help="graph kinds (default composed,per-node)")
    p.add_argument("--busy", type=int, default=1, help="cores kept busy by other processes (default 1)")
    p.add_argument("--duration", default="1 s", help='simulated time of each graph (default "1 s")')
    p.add_argument("--out", type=Path, help="results file (JSON)")
    args = p.parse_args(argv)
    kinds = [k.strip() for k in args.kinds.split(",") if k.strip()]
    unknown = [k for k in kinds if k not in KINDS]
    if unknown or args.runs < 1 or args.busy < 0:
        print(f"python -m bench.soak: error: --kinds from {', '.join(KINDS)}; --runs >= 1; --busy >= 0",
              file=sys.stderr)  # fmt: skip
        return 2

    def save(results: dict[str, Any]) -> None:
        if args.out:
            args.out.write_text(json.dumps(results, indent=2) + "\n")

    try:
        results = soak(
            args.runs, kinds, args.busy, args.duration, log=lambda s: print(s, file=sys.stderr), save=save
        )
    except BenchError as exc:
        print(f"python -m bench.soak: error: {exc}", file=sys.stderr)
        return 2
    for kind in kinds:
        r = results[kind]
        print(
            f"{kind}: {r['runs']} runs ({r['graphs']} graphs), ok {r['ok']}, stall {r['stall']}, "
            f"hang {r['hang']}, failed {r['failed']}, median {r['wall_s_per_run_median']:.2f} s a run"
        )
    return 0 if all(results[k]["stall"] == results[k]["hang"] == 0 for k in kinds) else 1


if __name__ == "__main__":
    sys.exit(main())
