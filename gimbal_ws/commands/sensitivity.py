"""gimbal-ws sensitivity: Sobol first-order and total indices (SALib) of each metric to each varied
input of a Monte Carlo study file, its runs being Saltelli's design on the study machinery (the
compiled engine, Dask workers); sobol.csv, sobol.md, sobol.png and the study's own outputs
(docs/tuning.md)."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from gimbal_ws.commands import options as opt
from gimbal_ws.commands.argtypes import positive_int

HELP = "Sobol sensitivity indices of a Monte Carlo study's metrics to its inputs (SALib; docs/tuning.md)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("study", type=Path, help="Monte Carlo study YAML file (samples: + vary:; docs/studies.md)")
    opt.add_out(p, "output directory (default studies_out/<name>_sobol)")
    p.add_argument(
        "--samples", type=positive_int,
        help="base samples N, a power of 2 (runs: N x (inputs + 2)); default: the study's samples: "
        "(rounded down to a power of 2)",
    )  # fmt: skip
    opt.add_dask(p)
    p.add_argument(
        "--metrics", help="comma-separated <channel>.<metric> to chart (default: the spec's, else rms_error)"
    )
    opt.add_no_progress(p)


def sobol_study(study, samples: int | None):
    """The study as Saltelli's design of ``samples`` (or its own samples, a power of 2 below)."""
    from gimbal_ws.common.errors import UserError
    from gimbal_ws.study.saltelli import check_design

    if not study.vary:
        raise UserError(f"{study.path}: sensitivity needs a Monte Carlo study (samples: + vary:), not a grid")
    n = samples or (
        study.samples if study.sampling == "sobol" else 1 << max(1, study.samples.bit_length() - 1)
    )
    try:
        check_design(False, n)
    except ValueError as exc:
        raise UserError(f"--samples {n}: {exc}") from None
    return dataclasses.replace(study, sampling="sobol", samples=n)


def run(args: argparse.Namespace) -> int:
    import time

    from gimbal_ws.study.cluster import start_workers

    start_workers(args.workers, args.scheduler)  # beside the imports and the study's loading
    from gimbal_ws.commands.study import closing, progress
    from gimbal_ws.common.errors import UserError
    from gimbal_ws.study import sobol
    from gimbal_ws.study.execute import metric_columns, run_study, write_results
    from gimbal_ws.study.spec import load_study

    study = sobol_study(load_study(args.study), args.samples)
    asked = [m.strip() for m in args.metrics.split(",") if m.strip()] if args.metrics else None
    for m in asked or []:
        if m not in metric_columns():
            raise UserError(f"--metrics {m}: expected <channel>.<metric> of {', '.join(metric_columns())}")
    out = args.out or Path("studies_out") / f"{study.name}_sobol"
    out.mkdir(parents=True, exist_ok=True)
    print(f"Saltelli design: {study.samples} base samples x ({len(study.vary)} inputs + 2) = "
          f"{study.n_runs} runs x {len(study.loops)} loops")  # fmt: skip
    t0 = time.perf_counter()
    frame = run_study(study, out, workers=args.workers, scheduler=args.scheduler,
                      progress=progress(not args.no_progress))  # fmt: skip
    wall = time.perf_counter() - t0
    _, csv = write_results(frame, out)
    got = sobol.write(frame, study, out, metric_columns(), sobol.chart_metrics(study, asked))
    table = got["table"]
    for note in got["notes"]:
        print(note)
    for m in sobol.chart_metrics(study, asked):
        for loop in study.loops:
            t = table[(table["metric"] == m) & (table["loop"] == loop)]
            if len(t):
                top = t.sort_values("ST", ascending=False).iloc[0]
                print(
                    f"{loop} {m}: most sensitive to {top['input']} (S1 {top['S1']:.2f}, ST {top['ST']:.2f})"
                )
    return closing(
        study, wall, frame, csv, f"indices: {out / 'sobol.csv'}, table: {out / 'sobol.md'}, results: {csv}"
    )
