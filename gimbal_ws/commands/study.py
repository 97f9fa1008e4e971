"""gimbal-ws study: a parameter grid or Monte Carlo over a scenario, on the compiled engine, in
parallel on Dask distributed; results.parquet/csv, summary.json, report.md (docs/studies.md)."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from gimbal_ws.commands import options as opt
from gimbal_ws.common import startup
from gimbal_ws.common.errors import RunFailed, UserError

HELP = "run a parameter grid or Monte Carlo study of a scenario (local Dask cluster by default)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("study", type=Path, help="study YAML file (docs/studies.md; examples in studies/)")
    opt.add_out(p, "output directory (default studies_out/<name>)")
    opt.add_dask(p)
    p.add_argument("--only", type=int, metavar="INDEX", help="run only run INDEX and print its rows")
    p.add_argument("--record", action="store_true", help="with --only: record the run (MCAP) under --out")
    opt.add_engine(p, default="core", note="; core is compiled, the graph suits a few runs")
    opt.add_no_progress(p)


def progress(enabled: bool):
    if not enabled:
        return None
    start = time.perf_counter()

    def show(done: int, total: int) -> None:
        el = time.perf_counter() - start
        sys.stderr.write(f"\r{done}/{total} runs  {el:6.1f} s")
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return show


def _only(study, args, out: Path) -> int:
    from gimbal_ws.study.execute import evaluate, evaluate_graph

    if args.engine == "graph":
        rows = evaluate_graph(study, [args.only], out)
    else:
        record = out / f"run_{args.only}" if args.record else None
        rows = evaluate(study, args.only, record=record)
        if record is not None:
            rows = _check_recorded(rows, record)
    for row in rows:
        print(
            json.dumps({k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()})
        )
    if args.record:
        print(f"recordings: {out / f'run_{args.only}'}")
    return 0 if all(r["status"] == "ok" for r in rows) else 1


def _check_recorded(rows: list[dict], record: Path) -> list[dict]:
    """Metrics from the recordings themselves (what `gimbal-ws inspect` shows): they equal the
    in-memory ones (tests/test_study.py checks it)."""
    from gimbal_ws.analysis.metrics import compute_metrics
    from gimbal_ws.rundata.load import load_traces
    from gimbal_ws.study.execute import metric_row

    out = []
    for row in rows:
        bags = sorted(record.glob(f"*__{row['loop']}"))
        if row["status"] == "ok" and bags:
            row = {**row, **metric_row(compute_metrics(load_traces(bags[0])))}
        out.append(row)
    return out


def run(args: argparse.Namespace) -> int:
    # loaded as the run command loads (gimbal_ws.common.startup), so the interpreter's exit does
    # not walk the objects of numba, pandas, Dask and matplotlib again (over half a second)
    with startup.loading():
        from gimbal_ws.study.cluster import start_workers

        if args.only is None and args.engine != "graph":
            start_workers(args.workers, args.scheduler)  # beside the study's imports and loading
        from gimbal_ws.study.spec import load_study

    study = load_study(args.study)
    out = args.out or Path("studies_out") / study.name
    if args.record and args.only is None:
        raise UserError("--record needs --only INDEX (one run recorded; a study records nothing)")
    if args.only is not None:
        if not 0 <= args.only < study.n_runs:
            raise UserError(f"--only {args.only}: the study has runs 0..{study.n_runs - 1}")
        out.mkdir(parents=True, exist_ok=True)
        return _only(study, args, out)
    if args.engine == "graph" and study.n_runs * len(study.loops) > 20:
        raise UserError(
            f"--engine graph: {study.n_runs} runs x {len(study.loops)} loops through the node graph would "
            "take long; use it for at most 20 (e.g. with --only), the compiled engine for studies"
        )
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    if args.engine == "graph":
        import pandas as pd

        from gimbal_ws.study.execute import columns, evaluate_graph, here

        frame = pd.DataFrame(evaluate_graph(study, list(range(study.n_runs)), out), columns=columns(study))
        return _report(study, out, frame, here, time.perf_counter() - t0)
    from gimbal_ws.study.execute import run_study
    from gimbal_ws.study.report import warm_figures

    # the report is written while the cluster is up (a worker draws the figures, warmed meanwhile)
    return run_study(
        study, out, workers=args.workers, scheduler=args.scheduler, progress=progress(not args.no_progress),
        meanwhile=lambda offload: _meanwhile(offload, warm_figures),
        finish=lambda frame, offload: _report(study, out, frame, offload, time.perf_counter() - t0),
    )  # fmt: skip


def _meanwhile(offload, warm_figures):
    """While the runs go on: the figures' imports in the worker that will draw them, and pandas
    here (the results frame's: the chunks' files are made without it; imported after the runs, it
    would delay the figures, which are drawn from the frame)."""
    drawing = offload(warm_figures)
    import pandas  # noqa: F401

    return drawing


def _report(study, out: Path, frame, offload, wall: float) -> int:
    """results, summary.json and report.md (its figures by ``offload`` and here), the printed
    verdicts; ``wall``: the runs' time."""
    from gimbal_ws.study.execute import write_results
    from gimbal_ws.study.report import figures, markdown, summarize, write_summary

    drawn = figures(frame, study, out, offload)  # a figure drawn beside what follows
    pq, csv = write_results(frame, out)
    summary = summarize(frame, study)
    summary["wall_s"] = wall
    write_summary(summary, out / "summary.json")
    figs = drawn()
    (out / "report.md").write_text(markdown(summary, study, figs, wall), encoding="utf-8")
    if study.sampling == "sobol":  # the file asks for Saltelli's design: its indices too
        from gimbal_ws.study import sobol
        from gimbal_ws.study.execute import metric_columns

        sobol.write(frame, study, out, metric_columns(), sobol.chart_metrics(study, None))
        print(f"Sobol indices: {out / 'sobol.csv'}, {out / 'sobol.md'}")
    for loop, e in summary["loops"].items():
        y = e.get("yield")
        ys = f", yield {100 * y['all']:.1f} %" if y else ""
        print(f"{loop}: {e['ok']}/{e['runs']} ok{ys}")
    outputs = f"results: {csv} ({pq.name}), summary: {out / 'summary.json'}, report: {out / 'report.md'}"
    return closing(study, wall, frame, csv, outputs)


def closing(study, wall: float, frame, csv: Path, outputs: str) -> int:
    """A study command's last lines: its runs and time, what it wrote; a failed run fails it."""
    print(f"{study.n_runs} runs x {len(study.loops)} loops in {wall:.1f} s")
    print(outputs)
    bad = int((frame["status"] == "failed").sum())
    if bad:
        raise RunFailed(f"{bad} run-loop(s) failed; see the error column of {csv}")
    return 0
