"""gimbal-ws paper: every experiment of the paper (Test 1, Test 2, tracking), both loops, through the
node graph, into one directory: the recordings, Figs 8-11, 13, 14 (PNG), metrics.json and report.md.

Each recording is loaded once (by the batch, for its metrics) and the same traces feed the figures,
which a side process draws while the other runs go on (gimbal_ws.report.paper_side).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import platform
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gimbal_common.names import CHANNELS, LOOPS

from gimbal_ws.commands import options as opt
from gimbal_ws.commands.argtypes import positive_float
from gimbal_ws.common.catalog import PAPER_SCENARIOS, SCENARIO_DIR, default_jobs
from gimbal_ws.common.errors import RunFailed, UserError
from gimbal_ws.common.interrupt import RunStop

if TYPE_CHECKING:
    from gimbal_ws.batch.runs import RunOutcome

HELP = "run every experiment of the paper with both loops through the node graph: figures, metrics, report"
DEFAULT_OUT = Path("out/paper")
QUICK_DURATION = 0.5  # s per run with --quick
MARKER = ".gimbal-ws-paper"


def add_arguments(p: argparse.ArgumentParser) -> None:
    opt.add_out(p, f"output directory (default {DEFAULT_OUT})", default=DEFAULT_OUT)
    opt.add_engine(p)
    opt.add_jobs(p)
    opt.add_composed(p)
    p.add_argument(
        "--quick", action="store_true", help=f"shortened runs ({QUICK_DURATION:g} s each), for tests"
    )
    p.add_argument(
        "--duration",
        type=positive_float,
        help="simulated seconds per run (shortened study; default: each scenario's)",
    )
    p.add_argument("--only", help="comma-separated subset of the paper's scenarios (e.g. test1_S1,test2_a4)")
    p.add_argument(
        "--scenario-dir", type=Path, default=SCENARIO_DIR, help="where the paper's scenario files are"
    )
    opt.add_force(p, "a previous paper output in --out (only its own files)")
    opt.add_timeout(p, "a node may stay silent before its run fails")
    opt.add_set(p)
    opt.add_no_progress(p)


@dataclass
class PaperResult:
    out: Path
    outcomes: list[RunOutcome]
    rows: list[dict[str, Any]]
    claims: list[Any]
    figures: list[Path]
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def report(self) -> Path:
        return self.out / "report.md"

    @property
    def metrics_json(self) -> Path:
        return self.out / "metrics.json"

    @property
    def failed(self) -> list[RunOutcome]:
        return [o for o in self.outcomes if not o.ok]


def _own_names() -> set[str]:
    from gimbal_ws.report.paper_figures import PAPER_FIGURES

    names = {MARKER, "metrics.json", "report.md", *(f.filename for f in PAPER_FIGURES)}
    return names | {f"{s}__{lp}" for s in PAPER_SCENARIOS for lp in LOOPS}


def prepare_out(out: Path, force: bool) -> None:
    """Refuse a non-empty ``out`` unless ``force``; then remove only the files a paper run writes."""
    from gimbal_ws.commands.outdir import remove_own

    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: exists and is not a directory")
    if out.is_dir() and any(out.iterdir()):
        if not force:
            raise UserError(
                f"--out {out}: exists and is not empty; pass --force to replace a previous paper output "
                "(only its own files are removed) or choose another directory"
            )
        remove_own(out, _own_names())
    out.mkdir(parents=True, exist_ok=True)


def select(only: str | None) -> list[str]:
    if not only:
        return list(PAPER_SCENARIOS)
    names = [n.strip() for n in only.split(",") if n.strip()]
    unknown = [n for n in names if n not in PAPER_SCENARIOS]
    if unknown or not names:
        raise UserError(
            f"--only: {', '.join(unknown) or '(empty)'}: expected paper scenario names: "
            + ", ".join(PAPER_SCENARIOS)
        )
    return [n for n in PAPER_SCENARIOS if n in names]


def load_configs(
    names: list[str], scenario_dir: Path, duration: float | None, settings: list | None = None
) -> list[Any]:
    """RunConfigs for each named scenario with both loops (a bad file is a UserError)."""
    from gimbal_ws.rundata.runconfig import from_scenario
    from gimbal_ws.scenario import load_scenario

    missing = [n for n in names if not (scenario_dir / f"{n}.yaml").is_file()]
    if missing:
        raise UserError(f"{scenario_dir}: missing paper scenarios: {', '.join(f'{n}.yaml' for n in missing)}")
    configs = []
    for name in names:
        path = scenario_dir / f"{name}.yaml"
        scenario = load_scenario(path, settings=settings)
        if scenario.name != name:
            raise UserError(f"{path}: name: expected '{name}' (the paper's runs are known by name)")
        for loop in LOOPS:
            config = from_scenario(scenario, loop)
            if duration is not None:
                config = dataclasses.replace(config, duration=float(duration))
                if config.n_steps < 10:
                    raise UserError(f"--duration {duration:g} s: fewer than 10 control steps")
            configs.append(config)
    return configs


def _run_fields(o: RunOutcome, engine: str) -> dict[str, Any]:
    return {
        "engine": engine,
        "duration_s": o.config.duration,
        "wall_s": o.wall_s,
        "real_time_factor": o.real_time_factor,
        "load_s": o.load_s,
    }


def metrics_rows(outcomes: list[RunOutcome], engine: str) -> list[dict[str, Any]]:
    """metrics.json rows: the batch's metrics of each run and channel (gimbal_ws.analysis.metrics) and the
    run's timing; failed runs get rows with null metrics."""
    from gimbal_ws.analysis.metrics import ERROR_METRICS, STEP_METRICS

    contract = ("scenario", "loop", "channel", *STEP_METRICS, *ERROR_METRICS)  # each row's first keys
    rows = []
    for o in outcomes:
        if not o.ok:
            for channel in CHANNELS:
                row = dict.fromkeys(contract)
                row.update(scenario=o.config.scenario, loop=o.config.loop, channel=channel)
                row.update(status="failed", error=(o.error or "").splitlines()[0], **_run_fields(o, engine))
                rows.append(row)
            continue
        for m in o.metrics:
            row = {k: m.get(k) for k in contract}
            row.update({k: v for k, v in m.items() if k not in row})
            row.update(status="ok", **_run_fields(o, engine))
            rows.append(row)
    return rows


def _runs_table(outcomes: list[RunOutcome]) -> list[dict[str, Any]]:
    return [
        {
            "run": o.config.run_name,
            "scenario": o.config.scenario,
            "loop": o.config.loop,
            "duration_s": o.config.duration,
            "wall_s": o.wall_s if math.isfinite(o.wall_s) else None,
            "real_time_factor": o.real_time_factor if math.isfinite(o.real_time_factor) else None,
            "load_s": o.load_s if math.isfinite(o.load_s) else None,
            "error": o.error,
        }
        for o in outcomes
    ]


def execute(configs: list[Any], out_dir: Path, **kwargs: Any) -> list[RunOutcome]:
    """``gimbal_ws.batch.runs.execute``, imported when a paper runs (building the CLI must not)."""
    from gimbal_ws.batch.runs import execute as execute_runs

    return execute_runs(configs, out_dir, **kwargs)


def run_paper(
    out: Path = DEFAULT_OUT,
    *,
    engine: str = "graph",
    jobs: int | None = None,
    duration: float | None = None,
    only: str | None = None,
    scenario_dir: Path = SCENARIO_DIR,
    force: bool = False,
    timeout: float = 5.0,
    show_progress: bool = True,
    composed: bool = False,
    settings: list | None = None,
    log=print,
    stop: RunStop | None = None,
) -> PaperResult:
    """Run the paper's experiments and write the recordings, figures, metrics.json and report.md.
    Through the graph, the command's fork server starts first (``gimbal_ws.graph.spawner.serving``): its
    imports for the nodes overlap this process's own, and every run's processes are forked by it (the
    caller's, if it already holds one: ``run``)."""
    from gimbal_ws.commands.run import graph_server

    with graph_server(engine):
        return _run_paper(
            out, engine=engine, jobs=jobs, duration=duration, only=only, scenario_dir=scenario_dir,
            force=force, timeout=timeout, show_progress=show_progress, composed=composed,
            settings=settings, log=log, stop=stop,
        )  # fmt: skip


def _run_paper(
    out: Path,
    *,
    engine: str,
    jobs: int | None,
    duration: float | None,
    only: str | None,
    scenario_dir: Path,
    force: bool,
    timeout: float,
    show_progress: bool,
    composed: bool,
    settings: list | None,
    log,
    stop: RunStop | None,
) -> PaperResult:
    from gimbal_ws.report.paper_side import SideWork

    t_start = time.perf_counter()
    jobs = default_jobs() if jobs is None else jobs
    if jobs < 1:
        raise UserError("--jobs must be at least 1")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise UserError(f"--duration {duration}: expected a time > 0 s")
    if engine not in ("graph", "core"):
        raise UserError(f"--engine {engine}: expected graph or core")
    out, scenario_dir = Path(out), Path(scenario_dir)
    names = select(only)
    configs = load_configs(names, scenario_dir, duration, settings)
    prepare_out(out, force)
    (out / MARKER).write_text("written by gimbal-ws paper; --force removes only its own files\n")
    trk = [c for c in configs if c.kind == "angle"] or configs
    shortened = []
    if duration is not None:
        shortened.append(f"{duration:g} s per run")
    if only:
        shortened.append(f"only {', '.join(names)}")
    timings = {"load scenarios": time.perf_counter() - t_start}

    log(
        f"paper: {len(configs)} runs ({len(names)} scenarios × 2 loops), engine {engine}, {jobs} in parallel"
        + (f", {duration:g} s each (shortened)" if duration is not None else "")
        + f" -> {out}",
        flush=True,
    )
    # The linear analysis and the figures in a process of their own, beside the runs (paper_side).
    note = "(SHORTENED RUN)" if shortened else ""
    side = SideWork(out, [(c.scenario, c.loop) for c in configs], trk[0], note)
    interrupted = True
    try:
        t0 = time.perf_counter()
        outcomes = execute(
            configs,
            out,
            engine=engine,
            jobs=jobs,
            timeout=timeout,
            show_progress=show_progress,
            keep_traces=True,
            composed=composed,
            stop=stop,
            on_settled=side.settled,
        )
        t_exec = time.perf_counter() - t0
        if stop is not None and stop.requested.is_set():  # no figures, metrics or report from part of a paper
            timings = {"total to the report": time.perf_counter() - t_start}
            return PaperResult(out, outcomes, [], [], [], timings)
        t_load = sum(o.load_s for o in outcomes if math.isfinite(o.load_s))
        # A graph run's recording is loaded while the next run goes (gimbal_ws.batch.runs): a part of
        # the runs' stage, not after it.
        timings[f"runs through the {engine} (recorded, each recording loaded)"] = t_exec
        timings["of which loading the recordings (once each, beside the next runs)"] = t_load

        from gimbal_ws.analysis.metrics import write_metrics_json
        from gimbal_ws.report import judge_claims, markdown

        t0 = time.perf_counter()
        rows = metrics_rows(outcomes, engine)
        figs = side.figures(outcomes)
        analysis = side.analysis()
        timings["linear analysis, figures (left after the last run)"] = time.perf_counter() - t0
        interrupted = False
    finally:
        side.close(abort=interrupted)
    for o in outcomes:
        o.traces = None  # the figures are drawn: free the arrays

    write_metrics_json(rows, out / "metrics.json")
    claims = judge_claims(rows, analysis)
    timings["total to the report"] = time.perf_counter() - t_start
    setup = {
        "engine": engine,
        "composed": composed,
        "jobs": jobs,
        "cpus": os.cpu_count(),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
        f"Python {sys.version.split()[0]}",
        "scenario_dir": str(scenario_dir),
        "shortened": "; ".join(shortened),
        "timings": timings,
    }
    text = markdown(
        rows=rows,
        runs=_runs_table(outcomes),
        figures=[(spec, path.name) for spec, path in figs],
        analysis=analysis,
        setup=setup,
        claims=claims,
    )
    (out / "report.md").write_text(text, encoding="utf-8")
    return PaperResult(out, outcomes, rows, claims, [p for _, p in figs], timings)


def run(args: argparse.Namespace) -> int:
    from gimbal_ws.commands.run import graph_server, summary_table

    duration = args.duration if args.duration is not None else (QUICK_DURATION if args.quick else None)
    # The fork server first: its imports for the nodes overlap those of the settings (numpy, pydantic).
    with RunStop().installed() as stop, graph_server(args.engine):
        result = run_paper(
            args.out, engine=args.engine, jobs=args.jobs, duration=duration, only=args.only,
            scenario_dir=args.scenario_dir, force=args.force, timeout=args.timeout,
            show_progress=not args.no_progress, composed=args.composed,
            settings=opt.parse_settings(args.settings), stop=stop,
        )  # fmt: skip
    print(summary_table(result.outcomes))
    if stop.requested.is_set():
        ran = sum(o.ok for o in result.outcomes)
        print(
            f"interrupted: {ran} of {len(result.outcomes)} run(s) completed (recordings in {result.out});"
            " no figures, metrics or report",
            file=sys.stderr,
        )
        return stop.exit_code
    print("claims: " + ", ".join(f"{c.key} {c.verdict}" for c in result.claims))
    t = result.timings
    print(f"wall time to the report: {t['total to the report']:.1f} s")
    print(f"report: {result.report}\nmetrics: {result.metrics_json}\nfigures and recordings: {result.out}")
    if result.failed:
        raise RunFailed(f"{len(result.failed)} of {len(result.outcomes)} run(s) failed; see {result.report}")
    return 0
