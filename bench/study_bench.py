"""Study and freqresp benchmarks (issue 15 targets), end to end through the CLI.

- Monte Carlo of studies/test2_a2_tolerances.yaml (test2_a2, 3 s, both loops) with N runs: the wall
  time of `gimbal-ws study` as a user runs it (process start, cluster start, runs, results, summary,
  report, figures), with 2 workers (the default on this 2-core machine) and with 1 (in-process);
  runs per second = runs / wall time.
- `gimbal-ws freqresp` of 4 frequencies (0.5, 1, 2, 5 Hz), end to end.

The machine's load is recorded beside each figure (load average, CPU steal over the measurement):
other processes share the cores, so compare figures of one run only.

    python bench/study_bench.py [--runs 1000] [--scaling-runs 200] [--big 10000] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
STUDY = REPO / "studies/test2_a2_tolerances.yaml"
GIMBAL_WS = Path(sys.executable).parent / "gimbal-ws"


def _steal() -> tuple[int, int]:
    with open("/proc/stat") as f:
        cpu = [int(x) for x in f.readline().split()[1:]]
    return cpu[7] if len(cpu) > 7 else 0, sum(cpu)


def _measure(cmd: list[str]) -> dict:
    s0, t0c = _steal()
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    s1, t1c = _steal()
    out = {
        "command": " ".join(cmd),
        "wall_s": round(wall, 2),
        "exit": proc.returncode,
        "load_avg_1min_before": round(load0, 2),
        "load_avg_1min_after": round(os.getloadavg()[0], 2),
        "steal_pct": round(100.0 * (s1 - s0) / max(1, t1c - t0c), 1),
    }
    if proc.returncode != 0:
        out["stderr"] = proc.stderr[-2000:]
    out["stdout_tail"] = proc.stdout.strip().splitlines()[-4:]
    return out


def _study_file(tmp: Path, runs: int) -> Path:
    text = STUDY.read_text().replace("samples: 1000", f"samples: {runs}")
    text = text.replace("scenario: ../scenarios/", f"scenario: {REPO}/scenarios/")
    f = tmp / f"mc_{runs}.yaml"
    f.write_text(text)
    return f


def study(tmp: Path, runs: int, workers: int) -> dict:
    f = _study_file(tmp, runs)
    out = tmp / f"out_{runs}_{workers}"
    r = _measure(
        [str(GIMBAL_WS), "study", str(f), "--workers", str(workers), "--out", str(out), "--no-progress"]
    )
    r.update(runs=runs, workers=workers, run_loops=2 * runs)
    r["runs_per_s"] = round(runs / r["wall_s"], 2)
    return r


def freqresp(tmp: Path) -> dict:
    return _measure([str(GIMBAL_WS), "freqresp", str(REPO / "scenarios/test2_a2.yaml"), "--input", "base.j",
                     "--output", "elevation", "--freqs", "0.5,1,2,5", "--out", str(tmp / "fr")])  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000, help="runs of the main Monte Carlo (2 workers)")
    ap.add_argument("--scaling-runs", type=int, default=200, help="runs for the 1- vs 2-worker rates")
    ap.add_argument("--big", type=int, default=0, help="also a Monte Carlo of this many runs (e.g. 10000)")
    ap.add_argument("--out", type=Path, default=REPO / "bench/study_results.json")
    args = ap.parse_args()
    results: dict = {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0]}}

    def save() -> None:  # after every stage: an interrupted bench keeps what it measured
        args.out.write_text(json.dumps(results, indent=2) + "\n")

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        # Warm the numba cache so no measurement includes a compilation.
        subprocess.run([str(GIMBAL_WS), "study", str(_study_file(tmp, 1)), "--workers", "1",
                        "--out", str(tmp / "warm"), "--no-progress"], capture_output=True)  # fmt: skip
        results["freqresp_4_frequencies"] = freqresp(tmp)
        save()
        print("freqresp", results["freqresp_4_frequencies"]["wall_s"], "s", flush=True)
        one = study(tmp, args.scaling_runs, 1)
        two = study(tmp, args.scaling_runs, 2)
        speedup = round(two["runs_per_s"] / one["runs_per_s"], 2)
        results["scaling"] = {"workers_1": one, "workers_2": two, "speedup_2_over_1": speedup}
        save()
        print("scaling", one["runs_per_s"], two["runs_per_s"], flush=True)
        results["monte_carlo"] = study(tmp, args.runs, 2)
        save()
        print("monte carlo", args.runs, results["monte_carlo"]["wall_s"], "s", flush=True)
        if args.big:
            results["monte_carlo_big"] = study(tmp, args.big, 2)
            print("monte carlo", args.big, results["monte_carlo_big"]["wall_s"], "s", flush=True)
    save()
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
