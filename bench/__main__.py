"""The benchmark suite, one subject per file: this checkout (A) against a baseline revision (B),
each command timed as a whole process, pair by pair in the same run.

    python -m bench [--baseline REV] [--only SUBJECT,...] [--quick] [--pairs N] [--out FILE]
    python -m bench --table bench/results.json      # the figures of a results file as Markdown

``make bench`` runs it (``BASELINE=REV``, ``BENCH_ARGS=...``) and writes bench/results.json.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from . import budget, engine, graph, paper, recording, startup, studies, verbs
from .harness import (
    ROOT,
    BenchError,
    Settings,
    Tree,
    baseline_tree,
    git,
    load,
    machine,
    measure_group,
    this_tree,
    venv_layer,
)

SUBJECTS = {
    "startup": startup,
    "engine": engine,
    "graph": graph,
    "recording": recording,
    "verbs": verbs,
    "studies": studies,
    "study-scale": SimpleNamespace(groups=studies.scale_groups),
    "budget": budget,
    "paper": paper,
}


def parse(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m bench", description=__doc__.splitlines()[0])
    p.add_argument(
        "--baseline",
        metavar="REV",
        help="the revision to measure against (built in a worktree"
        " of its own with its own venv, reused when built); without it: this tree alone",
    )
    p.add_argument(
        "--baseline-dir",
        type=Path,
        metavar="DIR",
        help="where the baseline's worktree is or is built (default: one per commit under"
        " ~/.cache/gimbal_ws/bench/)",
    )
    p.add_argument("--only", metavar="SUBJECT,...", help=f"a subset of {', '.join(SUBJECTS)}")
    p.add_argument(
        "--quick", action="store_true", help="short runs, one pair, no warm-up: a report, not a verdict"
    )
    p.add_argument("--pairs", type=int, help="counted rounds, each tree once a round (default 3; --quick 1)")
    p.add_argument("--warmup", type=int, help="rounds not counted, first (default 1; --quick 0)")
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results.json")
    p.add_argument(
        "--table", type=Path, metavar="RESULTS", help="print the figures of RESULTS as Markdown, run nothing"
    )
    a = p.parse_args(argv)
    names = [s for s in (a.only or ",".join(SUBJECTS)).split(",") if s]
    unknown = [s for s in names if s not in SUBJECTS]
    if unknown:
        p.error(f"unknown subject {', '.join(unknown)}; choose from {', '.join(SUBJECTS)}")
    a.subjects = names
    a.pairs = a.pairs if a.pairs is not None else (1 if a.quick else 3)
    a.warmup = a.warmup if a.warmup is not None else (0 if a.quick else 1)
    if a.pairs < 1 or a.warmup < 0:
        p.error("--pairs must be at least 1 and --warmup at least 0")
    return a


def main(argv: list[str] | None = None) -> int:
    a = parse(argv)
    if a.table is not None:
        print(markdown(json.loads(a.table.read_text())))
        return 0
    try:
        trees = [this_tree()]
        if a.baseline is not None or a.baseline_dir is not None:
            trees.append(_baseline(a, trees[0]))
    except BenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    results: dict[str, Any] = {
        "trees": {
            t.label: t.describe() | ({"rev": a.baseline} if t.label == "B" and a.baseline else {})
            for t in trees
        },
        "machine": machine(),
        "venv_layer": venv_layer(trees[0].root),
        "quick": a.quick,
        "pairs": a.pairs,
        "warmup": a.warmup,
        "load_at_start": load(),
        "subjects": {},
    }
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="gimbal-bench-") as tmp:
        for name in a.subjects:
            print(f"[{name}]", flush=True)
            started = time.perf_counter()
            got: dict[str, Any] = {"load_at_start": load()}
            try:
                for group in SUBJECTS[name].groups(a.quick):
                    got |= measure_group(group, trees, Settings(a.pairs, a.warmup, Path(tmp) / name))
            except BenchError as exc:  # one subject that cannot be measured is reported, the rest goes on
                print(f"  {name} not measured: {exc}", flush=True)
                got["error"] = str(exc)[:2000]
            got["load_at_end"] = load()
            got["bench_wall_s"] = time.perf_counter() - started
            results["subjects"][name] = got
            _write(a.out, results)
    results["bench_wall_s"] = time.perf_counter() - t0
    results["load_at_end"] = load()
    _write(a.out, results)
    print(markdown(results))
    print(f"written {a.out}")
    return 1 if any("error" in v for v in results["subjects"].values()) else 0


def _baseline(a: argparse.Namespace, this: Tree) -> Tree:
    """B: --baseline REV built to the layer of this tree's venv, or --baseline-dir alone (whatever
    that checkout holds, with its venv, which must be of the same layer)."""
    layer = venv_layer(this.root) or "setup-run"
    if a.baseline:
        return baseline_tree(a.baseline, layer, a.baseline_dir)
    root = a.baseline_dir.resolve()
    tree = Tree("B", root, git("rev-parse", "HEAD", cwd=root))
    if not tree.cli.exists() or venv_layer(root) != layer:
        raise BenchError(f"{root / '.venv'} is no venv of `make {layer}` (as this tree's): run it there")
    return tree


def _write(out: Path, results: dict[str, Any]) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=1) + "\n")


def markdown(r: dict[str, Any]) -> str:
    """One row per case: A's and B's median wall time, the ratio A/B of the pairs (median and
    min–max), the same for CPU time, and the figures the command prints (a run's step RTF)."""
    trees = r["trees"]
    pair = "B" in trees
    a_name = trees["A"]["commit"][:12]
    b_name = (trees["B"].get("rev") or trees["B"]["commit"][:12]) if pair else ""
    head = ["subject", "case", f"wall A ({a_name})"]
    head += [f"wall B ({b_name})", "A/B wall (min–max)", "A/B CPU (min–max)"] if pair else ["CPU A"]
    head += ["other figures"]
    rows = [head, ["---"] * len(head)]
    for subject, cases in r["subjects"].items():
        if "error" in cases:
            rows.append(
                [subject, "not measured: " + cases["error"][:120].replace("|", "/"), *[""] * (len(head) - 2)]
            )
            continue
        for name, c in cases.items():
            if not isinstance(c, dict):
                continue
            row = [subject, name, _s(c["wall_s"]["A"])]
            if pair:
                row += [_s(c["wall_s"]["B"]), _ratio(c["wall_s"]), _ratio(c["cpu_s"])]
            else:
                row += [_s(c["cpu_s"]["A"])]
            extra = [
                f"{k} A {v['A']['median']:.3g}"
                + (f", B {v['B']['median']:.3g}, A/B {_ratio(v)}" if "B" in v else "")
                for k, v in c.items()
                if k in ("step_rtf", "run_rtf", "cpu_per_step_us", "tree_rss_mib", "two_over_one")
            ]
            row.append("; ".join(extra))
            rows.append(row)
    return "\n".join("| " + " | ".join(row) + " |" for row in rows)


def _s(spread: dict[str, float]) -> str:
    return f"{spread['median']:.3g} s"


def _ratio(stats: dict[str, Any]) -> str:
    q = stats.get("A/B")
    return f"{q['median']:.2f} ({q['min']:.2f}–{q['max']:.2f})" if q else "–"


if __name__ == "__main__":
    sys.exit(main())
