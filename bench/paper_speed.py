"""``gimbal-ws paper --composed`` (what ``make paper`` runs) beside one or more baselines, measured in
the same run: the whole command's wall time, its CPU time (user + sys, every process of it:
the runs' processes, the fork server and the side process included) and its stages (from each
tree's report.md), each with the machine's load average (``uptime``) just before it.

Each baseline is a commit checked out in a temporary ``git worktree`` and run by the same venv
with that tree first on ``PYTHONPATH`` (``bench/speed.py``'s ``Tree``); the trees run alternately,
``--repeats`` rounds, and the figures are medians with their ratio to the first baseline. The
machine is shared: compare the ratios (and the CPU time, which the load disturbs less).

    python bench/paper_speed.py [--baseline REV ...] [--repeats 2] [--only test1_S1,...] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from speed import BASELINE, GIMBAL_WS, ROOT, Tree, _check, baseline_tree, paper_stages, remove_tree  # noqa: E402


def measure_paper(tree: Tree, out: Path, extra: list[str] | None = None) -> dict[str, Any]:
    """One ``gimbal-ws paper --composed`` in ``tree`` into ``out`` (removed after): wall, CPU, the
    load average before it, its report's stages."""
    load = [round(v, 2) for v in os.getloadavg()]
    argv = [*GIMBAL_WS, "paper", "--composed", "--no-progress", "--force", "--out", str(out), *(extra or [])]
    wall, proc = tree.run(argv)
    _check(proc, f"paper ({tree.name})")
    stages = paper_stages(out / "report.md")
    shutil.rmtree(out, ignore_errors=True)
    return {"wall_s": wall, "cpu_s": tree.last_cpu_s, "loadavg": load, "stages": stages}


def bench_paper(baselines: list[str], repeats: int, extra: list[str]) -> dict[str, Any]:
    tmp = Path(tempfile.mkdtemp(prefix="bench_paper_speed_"))
    trees: list[Tree] = []
    try:
        for i, rev in enumerate(baselines):
            tree = baseline_tree(rev, tmp / f"b{i}")
            trees.append(tree)
        trees.append(Tree("new", ROOT))
        for tree in trees:
            tree.compile()
        # Warm-up (each tree's numba cache, the page cache): one shortened paper each, not counted.
        for tree in trees:
            measure_paper(tree, tmp / "warm", ["--only", "test1_S1", "--duration", "0.2"])
        runs: dict[str, list[dict[str, Any]]] = {t.name: [] for t in trees}
        for i in range(repeats):
            for tree in trees:
                runs[tree.name].append(measure_paper(tree, tmp / f"paper_{i}", extra))
    finally:
        for tree in trees:
            if tree.root != ROOT:
                remove_tree(tree)
        shutil.rmtree(tmp, ignore_errors=True)
    keys = ("wall_s", "cpu_s")
    summary = {n: {k: statistics.median(r[k] for r in rs) for k in keys} for n, rs in runs.items()}
    return {"baselines": baselines, "repeats": repeats, "args": extra, "summary": summary, "runs": runs}


def lines(result: dict[str, Any]) -> list[str]:
    names = list(result["summary"])
    ref = result["summary"][names[0]]
    out = [f"gimbal-ws paper --composed {' '.join(result['args'])}".rstrip()
           + f": medians of {result['repeats']}, ratios to {names[0]}"]  # fmt: skip
    for name in names:
        s = result["summary"][name]
        loads = " ".join(f"{r['loadavg'][0]:.1f}" for r in result["runs"][name])
        out.append(
            f"  {name:24s} wall {s['wall_s']:6.1f} s ({s['wall_s'] / ref['wall_s']:.2f})"
            f"   CPU {s['cpu_s']:6.1f} s ({s['cpu_s'] / ref['cpu_s']:.2f})   load before each: {loads}"
        )
    keys = list(dict.fromkeys(k for n in names for r in result["runs"][n] for k in r["stages"]))
    out.append("  stages (s, medians; each tree's report.md): " + " / ".join(names))
    for k in keys:
        vals = []
        for n in names:
            got = [r["stages"][k] for r in result["runs"][n] if k in r["stages"]]
            vals.append(f"{statistics.median(got):.1f}" if got else "–")
        out.append(f"    {k:52s} " + " / ".join(vals))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--baseline", action="append", help=f"a commit to compare against (repeatable; default {BASELINE})"
    )
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--only", help="a subset of the paper's scenarios (gimbal-ws paper --only)")
    p.add_argument("--duration", type=float, help="simulated seconds per run (gimbal-ws paper --duration)")
    p.add_argument("--out", type=Path, help="write the result as JSON")
    a = p.parse_args(argv)
    extra = (["--only", a.only] if a.only else []) + (["--duration", f"{a.duration:g}"] if a.duration else [])
    result = bench_paper(a.baseline or [BASELINE], a.repeats, extra)
    print("\n".join(lines(result)))
    if a.out:
        a.out.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
