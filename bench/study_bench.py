"""Study and freqresp benchmarks (issue 15 targets), end to end through the CLI, beside a baseline.

- Monte Carlo of studies/test2_a2_tolerances.yaml (test2_a2, 3 s, both loops) with ``--runs`` runs
  (1000): the wall time of `gimbal-ws study` as a user runs it (process start, cluster start, runs,
  results, summary, report, figures) with 1 worker (in-process) and with 2 (a local Dask cluster,
  the default on this 2-core machine); runs per second = runs / wall time, and their ratio.
- Against the baseline (``--baseline REV``, default BASELINE: main before this session's study
  changes), checked out in a temporary git worktree and run by the same venv with that tree first on
  PYTHONPATH (bench/speed.py's Tree): a ``--compare-runs`` Monte Carlo with 1 and with 2 workers and
  freqresp, old and new alternating, so both see the same load; the ratios, and whether the two
  trees' results.csv are byte-identical.
- `gimbal-ws freqresp` of 4 frequencies (0.5, 1, 2, 5 Hz), end to end.
- The targets of issue 15 beside the figures: the 1000-run Monte Carlo end to end required <= 60 s,
  goal <= 15 s; 2 workers >= 1.7x one (goal); freqresp of 4 frequencies <= 10 s. And whether the
  1-worker and 2-worker results.csv are byte-identical.

The machine's load is recorded beside each figure (load average, CPU steal over the measurement):
other processes share the cores, so compare figures of one run only.

    python bench/study_bench.py [--runs 1000] [--compare-runs 40] [--baseline REV] [--big 10000]
        [--out FILE.json]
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
BASELINE = "4c4b6fb"  # main before this session's study, set-up and freqresp changes (issue 15)
REQUIRED_S, GOAL_S, GOAL_SPEEDUP, FREQRESP_S = 60.0, 15.0, 1.7, 10.0

sys.path.insert(0, str(Path(__file__).resolve().parent))
import speed  # noqa: E402 - bench/speed.py: Tree, baseline_tree, remove_tree


def _steal() -> tuple[int, int]:
    with open("/proc/stat") as f:
        cpu = [int(x) for x in f.readline().split()[1:]]
    return cpu[7] if len(cpu) > 7 else 0, sum(cpu)


def _measure(cmd: list[str], tree: speed.Tree | None = None) -> dict:
    """Run cmd (from ``tree``: its sources first on PYTHONPATH; default this checkout) and time it."""
    tree = tree or speed.Tree("new", REPO)
    s0, t0c = _steal()
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=tree.env(), cwd=tree.root)
    wall = time.perf_counter() - t0
    s1, t1c = _steal()
    out = {
        "tree": tree.name,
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


def study(tmp: Path, runs: int, workers: int, tree: speed.Tree | None = None) -> dict:
    f = _study_file(tmp, runs)
    out = tmp / f"out_{runs}_{workers}_{(tree.name if tree else 'new').replace(' ', '_')}"
    r = _measure(
        [str(GIMBAL_WS), "study", str(f), "--workers", str(workers), "--out", str(out), "--no-progress"],
        tree,
    )
    r.update(runs=runs, workers=workers, run_loops=2 * runs)
    r["runs_per_s"] = round(runs / r["wall_s"], 2)
    r["results_csv"] = str(out / "results.csv")
    return r


def _same_csv(*runs: dict) -> bool:
    texts = [Path(r["results_csv"]).read_bytes() if Path(r["results_csv"]).is_file() else None for r in runs]
    return texts[0] is not None and all(t == texts[0] for t in texts)


def freqresp(tmp: Path, tree: speed.Tree | None = None) -> dict:
    name = (tree.name if tree else "new").replace(" ", "_")
    return _measure([str(GIMBAL_WS), "freqresp", str(REPO / "scenarios/test2_a2.yaml"), "--input", "base.j",
                     "--output", "elevation", "--freqs", "0.5,1,2,5", "--out", str(tmp / f"fr_{name}")],
                    tree)  # fmt: skip


def _warm(tmp: Path, tree: speed.Tree) -> None:
    """Fill the tree's numba cache (a compilation is no part of any figure)."""
    _measure([str(GIMBAL_WS), "study", str(_study_file(tmp, 1)), "--workers", "1",
              "--out", str(tmp / f"warm_{tree.name.replace(' ', '_')}"), "--no-progress"], tree)  # fmt: skip


def _load(r: dict) -> str:
    return f"{r['load_avg_1min_before']} -> {r['load_avg_1min_after']}, steal {r['steal_pct']} %"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000, help="runs of the Monte Carlo (1 and 2 workers)")
    ap.add_argument(
        "--compare-runs", type=int, default=40, help="runs of the Monte Carlo against the baseline"
    )
    ap.add_argument("--baseline", default=BASELINE, help="the baseline commit (default %(default)s)")
    ap.add_argument("--big", type=int, default=0, help="also a Monte Carlo of this many runs (e.g. 10000)")
    ap.add_argument("--out", type=Path, default=REPO / "bench/study_results.json")
    args = ap.parse_args()
    results: dict = {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0]}}

    def save() -> None:  # after every stage: an interrupted bench keeps what it measured
        args.out.write_text(json.dumps(results, indent=2) + "\n")

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        new = speed.Tree("new", REPO)
        old = speed.baseline_tree(args.baseline, tmp)
        try:
            for tree in (old, new):
                _warm(tmp, tree)
            # against the baseline, alternating (the same load for both)
            fr_old, fr_new = freqresp(tmp, old), freqresp(tmp, new)
            mc = {}
            for workers in (1, 2):
                mc[("old", workers)] = study(tmp, args.compare_runs, workers, old)
                mc[("new", workers)] = study(tmp, args.compare_runs, workers, new)
        finally:
            speed.remove_tree(old)
        results["freqresp_4_frequencies"] = fr_new
        b = results["baseline"] = {
            "rev": args.baseline,
            "freqresp_4_frequencies": fr_old,
            "freqresp_new_over_baseline_time": round(fr_new["wall_s"] / fr_old["wall_s"], 2),
            "results_csv_identical_to_baseline": _same_csv(*mc.values()),
        }
        for workers in (1, 2):
            o, n = mc[("old", workers)], mc[("new", workers)]
            b[f"monte_carlo_{workers}_worker"], b[f"monte_carlo_{workers}_worker_new"] = o, n
            b[f"runs_per_s_new_over_baseline_{workers}_worker"] = round(n["runs_per_s"] / o["runs_per_s"], 2)
        save()
        print(
            f"freqresp {fr_new['wall_s']} s (baseline {fr_old['wall_s']} s, load {_load(fr_new)})", flush=True
        )
        for workers in (1, 2):
            o, n = mc[("old", workers)], mc[("new", workers)]
            ratio = b[f"runs_per_s_new_over_baseline_{workers}_worker"]
            print(f"{args.compare_runs} runs, {workers} worker(s): {n['wall_s']} s, {n['runs_per_s']} runs/s"
                  f" (baseline {o['wall_s']} s, {o['runs_per_s']} runs/s: x{ratio}; load {_load(n)})",
                  flush=True)  # fmt: skip
        print(
            f"results.csv identical to the baseline's: {b['results_csv_identical_to_baseline']}", flush=True
        )
        one = study(tmp, args.runs, 1)
        save()
        two = study(tmp, args.runs, 2)
        speedup = round(two["runs_per_s"] / one["runs_per_s"], 2)
        results["monte_carlo"] = {"workers_1": one, "workers_2": two, "speedup_2_over_1": speedup,
                                  "results_csv_identical_1_vs_2_workers": _same_csv(one, two)}  # fmt: skip
        best = min(one["wall_s"], two["wall_s"])
        results["targets"] = {
            f"monte_carlo_{args.runs}_runs_s": best,
            "required_le_60_s": best <= REQUIRED_S,
            "goal_le_15_s": best <= GOAL_S,
            "speedup_2_over_1": speedup,
            "goal_speedup_ge_1_7": speedup >= GOAL_SPEEDUP,
            "freqresp_s": fr_new["wall_s"],
            "freqresp_le_10_s": fr_new["wall_s"] <= FREQRESP_S,
        }
        save()
        for label, r in (("1 worker", one), ("2 workers", two)):
            rate = f"{r['wall_s']} s, {r['runs_per_s']} runs/s"
            print(f"monte carlo {args.runs} runs, {label}: {rate} (load {_load(r)})", flush=True)
        print(f"2 workers / 1: x{speedup}; results.csv identical: "
              f"{results['monte_carlo']['results_csv_identical_1_vs_2_workers']}", flush=True)  # fmt: skip
        t = results["targets"]
        print(f"targets: {args.runs} runs {best} s (required <= {REQUIRED_S:g} s: {t['required_le_60_s']},"
              f" goal <= {GOAL_S:g} s: {t['goal_le_15_s']}); 2/1 workers x{speedup} (goal >= {GOAL_SPEEDUP}:"
              f" {t['goal_speedup_ge_1_7']}); freqresp {fr_new['wall_s']} s (<= {FREQRESP_S:g} s:"
              f" {t['freqresp_le_10_s']})", flush=True)  # fmt: skip
        if args.big:
            results["monte_carlo_big"] = study(tmp, args.big, 2)
            print("monte carlo", args.big, results["monte_carlo_big"]["wall_s"], "s", flush=True)
    save()
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
