"""gimbal-ws budget: the LOS jitter budget of a scenario, each error source alone and all together,
on the study machinery (in-process or on Dask); budget.csv, budget.md, budget.png (docs/budget.md)."""

from __future__ import annotations

import argparse
import math
import shutil
import time
from pathlib import Path

from gimbal_ws.commands import options as opt

HELP = "the LOS jitter budget of a scenario: every error source alone and all together"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=Path, help="scenario YAML file (docs/scenarios.md)")
    opt.add_loop(p, "run this loop only (default: the scenario's loop)")
    opt.add_dask(p)
    opt.add_out(p, "output directory (default budget_out/<scenario name>)")
    p.add_argument(
        "--requirement", metavar="ANGLE",
        help='the RMS jitter each axis must stay within, e.g. "50 urad" (default: the scenario\'s '
        "requirement:, if any)",
    )  # fmt: skip
    p.add_argument(
        "--sources",
        metavar="NAME,...",
        help="budget only these sources (default: every source the scenario turns on; names in budget.md)",
    )
    opt.add_no_progress(p)


def run(args: argparse.Namespace) -> int:
    from gimbal_ws.study.cluster import start_workers

    start_workers(args.workers, args.scheduler)  # beside the imports and the scenario's loading
    import pandas as pd

    from gimbal_ws.commands.study import progress as study_progress
    from gimbal_ws.common.errors import RunFailed, UserError
    from gimbal_ws.scenario.loader import load_scenario
    from gimbal_ws.study import budget as bd
    from gimbal_ws.study.execute import run_study

    scenario = load_scenario(args.scenario)
    requirement = None
    if args.requirement is not None:
        requirement = bd.parse_requirement(args.requirement, f"--requirement {args.requirement}")
    elif scenario.spec.requirement is not None:
        requirement = scenario.spec.requirement * 1e6
    every = bd.error_sources(scenario)
    names = [n.strip() for n in args.sources.split(",") if n.strip()] if args.sources else None
    sources = bd.select(every, names)
    if not sources:
        raise UserError(f"{args.scenario}: turns on no error source (docs/budget.md lists what counts)")
    loops = [args.loop] if args.loop else scenario.loops
    channels = list(scenario.spec.metrics.channels)
    study = bd.budget_study(scenario, loops, sources, every)
    out = args.out or Path("budget_out") / scenario.name
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    progress = study_progress(not args.no_progress)
    frame = run_study(study, out, workers=args.workers, scheduler=args.scheduler, progress=progress)
    shutil.rmtree(out / "partial", ignore_errors=True)
    wall = time.perf_counter() - t0
    tables = bd.table(frame, study, channels)
    elements = bd.loop_elements(scenario)
    rows_csv, md = [], [f"# LOS jitter budget: {scenario.name}", ""]
    md.append(
        "LOS jitter: the RMS about its mean of the LOS angle error over the last "
        f"{100 * scenario.spec.metrics.jitter_window:g} % of the run (metrics.jitter_window), µrad, "
        "per axis. "
        f"{len(study.cases)} runs per loop in {wall:.1f} s."
    )
    md.append("")
    for loop, rows in tables.items():
        rows_csv += [{"loop": loop, **r} for r in rows]
        md.append(bd.markdown(rows, channels, loop, scenario.name, requirement, sources, elements))
        png = out / (f"budget_{loop}.png" if len(loops) > 1 else "budget.png")
        bd.chart(rows, channels, png, f"{scenario.name}, {loop} loop", requirement)
    cols = ["source", "loop", "kind", *(f"{ch}_jitter_urad" for ch in channels),
            *(f"{ch}_run_jitter_urad" for ch in channels),
            *(f"{ch}_of_total_pct" for ch in channels), *(f"{ch}_share_pct" for ch in channels),
            "share_pct", "status", "error"]  # fmt: skip
    pd.DataFrame(rows_csv, columns=cols).to_csv(out / "budget.csv", index=False)
    text = "\n".join(md)
    (out / "budget.md").write_text(text, encoding="utf-8")
    print(text)
    print(f"budget: {out / 'budget.csv'}, {out / 'budget.md'}, chart: {out}/budget*.png")
    bad = [r for r in rows_csv if r["status"] != "ok"]
    if bad:
        first = next((r["error"] for r in bad if r["error"]), "")
        raise RunFailed(f"{len(bad)} budget run(s) did not run: {first.splitlines()[0] if first else ''}")
    total = [r for r in rows_csv if r["kind"] == "total"]
    if requirement is not None and any(r[f"{ch}_jitter_urad"] > requirement for r in total for ch in channels
                                       if math.isfinite(r[f"{ch}_jitter_urad"])):  # fmt: skip
        return 1
    return 0
