"""gimbal-ws run: one scenario, one or both loops, through the node graph (default) or the engine."""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from gimbal_common.names import LOOP_CHOICES

from gimbal_ws.commands import options as opt
from gimbal_ws.commands.outdir import default_out, refuse_or_replace
from gimbal_ws.common import startup
from gimbal_ws.common.errors import RunFailed, UserError
from gimbal_ws.common.interrupt import RunStop

if TYPE_CHECKING:
    from gimbal_ws.batch.runs import RunOutcome

HELP = "run a scenario through the ROS 2 node graph (or the in-process engine) and record it to MCAP"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=Path, help="scenario YAML file (docs/scenarios.md)")
    opt.add_loop(p, "override the scenario's loop", choices=LOOP_CHOICES)
    opt.add_out(p, "output directory (default runs/<scenario>-<time>)")
    opt.add_force(p, "the recordings of this scenario's runs in --out (only those)")
    opt.add_engine(p)
    opt.add_mode(p)
    opt.add_jobs(p, realtime=True)
    opt.add_graph_kind(p)
    p.add_argument(
        "--no-pin",
        action="store_true",
        help="do not pin the plant and controllers to one CPU and the other nodes to the rest",
    )
    p.add_argument("--split-controllers", action="store_true", help="one controller node per channel")
    opt.add_timeout(p, "a node may stay silent before its run fails")
    p.add_argument(
        "--executor",
        choices=("events", "single_threaded"),
        default="events",
        help="the nodes' rclpy executor: events (EventsExecutor, default, ~3x faster) or single_threaded",
    )
    p.add_argument(
        "--open-network", action="store_true", help="discovery beyond localhost (hardware in the loop)"
    )
    opt.add_no_progress(p)
    opt.add_set(p)


def _fmt(v: float, digits: int = 3) -> str:
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def limit_note(metrics: list[dict]) -> str:
    """Where a run's drives or joints were at a limit or went without input (gimbal_ws.analysis.metrics
    LIMIT_METRICS, MISSING_METRICS), e.g. "elevation at stop 3.37 s, voltage saturated 3.05 s";
    "" when nowhere."""
    from gimbal_ws.analysis.metrics import LIMIT_WORDS

    parts = []
    for m in metrics:
        said = [f"{w} {m[k]:.2f} s" for k, w in LIMIT_WORDS.items() if (m.get(k) or 0.0) > 0.0]
        if said:
            parts.append(f"{m['channel']} " + ", ".join(said))
    return "; ".join(parts)


def summary_table(outcomes: list[RunOutcome]) -> str:
    """One row per run and channel: overshoot (%), rise and settling time (s), steady-state and RMS
    error in the commanded quantity's unit (deg/s for rate runs, deg for tracking runs), LOS jitter
    (µrad), two real-time factors (simulated s per wall s): ``RTF step`` of the stepping alone and
    ``RTF run`` of the run's whole job (start-up, stepping, recording, metrics), what the user waits
    for (a realtime run has none: its ``real time:`` row gives its plant time, overruns, tick
    lateness, sample-to-command latency and messages not sent); a failed or interrupted run says so; a
    degraded realtime run (gimbal_ws.graph.realtime_report: > 1 % lost, unsent or late) is marked and its
    shortfalls listed; a run whose drives saturated or whose joints met their stops says for how long."""
    cols = ("OS %", "rise s", "settle s", "ss err", "rms err", "unit", "jit µrad", "RTF step", "RTF run")
    cols += ("status",)
    widths = (7, 7, 8, 8, 8, 5, 9, 8, 7, 8)
    head = f"{'run':34} {'channel':9} " + " ".join(f"{c:>{w}}" for c, w in zip(cols, widths, strict=True))
    rows = [head, "-" * len(head)]
    for o in outcomes:
        if not o.ok:
            what = "INTERRUPTED" if o.interrupted else "FAILED"
            if o.reached_s is not None:  # a run that stepped: where it stopped
                what += f" at {o.reached_s:.6g} of {o.config.duration:g} s"
            rows.append(f"{o.config.run_name:34} {what}: {o.error.splitlines()[0]}")
            continue
        unit = "deg" if o.config.kind == "angle" else "deg/s"
        # Real time runs at real time by design: its rows speak of lateness instead (below).
        rtf, run_rtf = (None, None) if o.realtime else (o.real_time_factor, o.run_real_time_factor)
        for m in o.metrics:
            rows.append(
                f"{o.config.run_name:34} {m['channel']:9} {_fmt(m['overshoot_pct'], 1):>7} "
                f"{_fmt(m['rise_time_s']):>7} {_fmt(m['settling_time_s']):>8} "
                f"{_fmt(m['steady_state_error']):>8} {_fmt(m['rms_error']):>8} {unit:>5} "
                f"{_fmt(m.get('los_jitter_urad'), 1):>9} {_fmt(rtf, 1):>8} {_fmt(run_rtf, 1):>7}"
                f" {'degraded' if o.degraded else 'ok':>8}"
            )
        if o.realtime:
            rows.append(f"{'':34} real time: {o.realtime.summary()}")
        if o.degraded:
            rows.append(f"{'':34} degraded: " + "; ".join(o.degraded))
        limits = limit_note(o.metrics)
        if limits:
            rows.append(f"{'':34} limits: {limits}")
    rows.append("OS: overshoot; settle: 2 % band; ss err: steady-state error (last 10 %); jit: LOS jitter")
    rows.append("RTF: simulated seconds per wall second of stepping (docs/scenarios.md#metrics)")
    return "\n".join(rows)


def wall_line(outcomes: list[RunOutcome], wall_s: float) -> str:
    """The command's wall time against the simulated time its runs reached (of runs interrupted or
    failed, what their recordings hold, beside what was planned); of real-time runs, how well real
    time held over all of them instead (a speed-up means nothing there)."""
    from gimbal_ws.common.timing import real_time_factor

    planned = sum(o.config.duration for o in outcomes)
    sim = sum(o.simulated_s for o in outcomes) if any(not o.ok for o in outcomes) else planned
    simulated = f"{sim:g} s" if sim == planned else f"{sim:.6g} of {planned:g} s"
    reports = [o.realtime for o in outcomes if o.realtime is not None]
    if not reports:
        rtf = real_time_factor(sim, wall_s)
        return f"wall time {wall_s:.1f} s for {simulated} simulated ({rtf:.1f}x real time)"
    from gimbal_ws.graph.realtime_report import format_us

    ticks, overruns = sum(r.ticks for r in reports), sum(r.overruns for r in reports)
    line = f"wall time {wall_s:.1f} s for {len(reports)} real-time run(s) of {simulated} simulated: "
    line += f"{overruns} of {ticks} ticks overran"
    for what, key in (("lateness", "lateness_us"), ("sample to command", "latency_us")):
        p99 = [getattr(r, key)["p99"] for r in reports if "p99" in getattr(r, key)]
        peak = [getattr(r, key)["max"] for r in reports if "max" in getattr(r, key)]
        if p99:
            line += f", {what} p99 {format_us(max(p99))} (max {format_us(max(peak))})"
    return line + f", {sum(r.unsent for r in reports)} messages not sent, {sum(r.lost for r in reports)} lost"


def run(args: argparse.Namespace) -> int:
    if args.mode == "realtime" and args.engine == "core":
        raise UserError("--mode realtime needs --engine graph (the engine has no wall clock)")
    t0 = time.perf_counter()
    with graph_server(args.engine):  # importing for the nodes while this process loads the rest
        return _run(args, t0)


@contextlib.contextmanager
def graph_server(engine: str) -> Iterator[None]:
    """Graph runs: the command's fork server (``gimbal_ws.graph.spawner.serving``), started first, so that
    its imports for the nodes overlap this process's own (the runner, the scenario, the batch); the
    one already held, if there is one."""
    if engine != "graph":
        yield
        return
    from gimbal_ws.graph.spawner import serving, shared

    if shared() is not None:
        yield
        return
    with serving():
        yield


def graph_and_jobs(args: argparse.Namespace, n_runs: int) -> tuple[bool, int | None]:
    """The graph kind and the runs at once: in real time what the cores hold, said in one line
    (``gimbal_ws.graph.realtime_plan``); else as asked (default one process per node, one run per
    core)."""
    if args.engine == "graph" and args.mode == "realtime":
        from gimbal_ws.graph.realtime_plan import plan_realtime

        plan = plan_realtime(args.composed, args.jobs, n_runs)
        print(plan.line, flush=True)
        return plan.composed, plan.jobs
    return bool(args.composed), args.jobs


def _run(args: argparse.Namespace, t0: float) -> int:
    with startup.loading():  # (gimbal_ws.common.startup)
        startup.import_numpy()  # before anything imports it: its BLAS on one thread
        from gimbal_ws.batch.runs import execute
        from gimbal_ws.rundata.runconfig import load_configs

        configs = load_configs(
            args.scenario, args.loop, args.split_controllers, opt.parse_settings(args.settings)
        )
        if args.engine == "core":  # what the run imports as it starts
            import gimbal_ws.engine.run  # noqa: F401
            import gimbal_ws.recording.writer  # noqa: F401

            startup.leave_when_done()  # the recordings are closed when the verb returns
    out = args.out or default_out(configs[0].scenario)
    refuse_or_replace(out, {c.run_name for c in configs}, args.force)
    composed, jobs = graph_and_jobs(args, len(configs))
    with RunStop().installed() as stop:
        outcomes = execute(
            configs, out, engine=args.engine, mode=args.mode, jobs=jobs, composed=composed,
            localhost_only=not args.open_network, timeout=args.timeout, executor=args.executor,
            pin_cpus=not args.no_pin, show_progress=not args.no_progress, stop=stop,
        )  # fmt: skip
    print(summary_table(outcomes))
    print(wall_line(outcomes, time.perf_counter() - t0))
    print(f"recordings: {out}")
    if stop.requested.is_set():
        ran = sum(o.ok for o in outcomes)
        print(f"interrupted: {ran} of {len(outcomes)} run(s) completed", file=sys.stderr)
        return stop.exit_code
    failed = [o for o in outcomes if not o.ok]
    if failed:
        raise RunFailed(f"{len(failed)} of {len(outcomes)} run(s) failed")
    return 0
