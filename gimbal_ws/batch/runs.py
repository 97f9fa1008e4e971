"""Many runs at once: each through the node graph (its own private domain) or the in-process engine,
``jobs`` in parallel, with one progress bar. A graph run's metrics come from its recording; an
engine run's from its traces in memory (equal to its recording: a test checks)."""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
import traceback
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gimbal_ws.common.catalog import default_jobs  # noqa: F401 (re-exported)
from gimbal_ws.common.errors import RunFailed, RunInterrupted, UserError
from gimbal_ws.common.interrupt import RunStop
from gimbal_ws.common.timing import real_time_factor
from gimbal_ws.rundata.runconfig import RunConfig


@dataclass
class RunOutcome:
    config: RunConfig
    bag: Path
    wall_s: float = float("nan")  # wall time of the stepping (s): the graph's lockstep, the engine's loop
    error: str | None = None
    metrics: list[dict[str, Any]] = field(default_factory=list)
    traces: Any = field(default=None, repr=False)  # RunTraces, with keep_traces
    load_s: float = float("nan")  # wall time of loading the recording back (s); 0: traces from memory
    total_s: float = float("nan")  # wall time of the whole run: start-up, stepping, recording, traces

    interrupted: bool = False  # stopped (or never started) by SIGINT/SIGTERM
    progressed: int = 0  # the last step the plant reported done (a graph run's progress)
    realtime: Any = None  # RealtimeReport of a realtime graph run (gimbal_ws.graph.realtime_report)

    @property
    def degraded(self) -> list[str]:
        """A realtime run's shortfalls beyond 1 % (lost, unsent, overruns, slow); [] if none."""
        return self.realtime.problems() if self.realtime is not None else []

    @property
    def ok(self) -> bool:
        return self.error is None

    @property
    def reached_s(self) -> float | None:
        """Simulated seconds the run reached: its duration if it completed; else the steps its
        recording holds (the plant's last progress where there is no readable recording); None when
        neither says (not started, failed before its first progress report and recording)."""
        if self.ok:
            return self.config.duration
        from gimbal_ws.rundata.extent import recorded_steps

        steps = recorded_steps(self.bag) if self.bag.exists() else None
        if steps is None:
            steps = self.progressed or None
        return None if steps is None else steps * self.config.dt

    @property
    def simulated_s(self) -> float:
        """``reached_s``, 0 for a run that never stepped."""
        return self.reached_s or 0.0

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall second of the stepping alone."""
        return real_time_factor(self.config.duration, self.wall_s)

    @property
    def run_real_time_factor(self) -> float:
        """Simulated seconds per wall second of the whole run (what a user waits for, per run)."""
        return real_time_factor(self.config.duration, self.total_s)


def _load(bag: Path, mode: str):
    """The recording's traces (and the seconds it took): every metric comes from what was recorded."""
    from gimbal_ws.rundata.load import load_traces

    t0 = time.perf_counter()
    traces = load_traces(bag)
    if mode == "realtime":  # topics on their own timers: judge what the nodes saw
        from gimbal_ws.analysis.metrics import missing_by_channel

        missing = missing_by_channel(traces)  # what did not come, before holding it
        traces = traces.held()
        traces.metadata["missing_s"] = missing
    return traces, time.perf_counter() - t0


def worker_init() -> None:
    """A worker process of the runner's (an engine run's, the paper's side work): the runner
    handles SIGINT (it lets the running engine runs finish and starts no more), and the worker ends
    with the runner (``lifeline``)."""
    import signal

    from gimbal_common.ros.lifeline import PARENT_ENV, tie_to_parent

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    tie_to_parent(signal.SIGKILL, {PARENT_ENV: str(os.getppid())})


def _engine_job(config: RunConfig, bag: Path):
    """In a worker process: run and record; the metrics come from the traces in memory, which
    equal the recording (tests/test_engine_recording.py), so nothing is loaded back."""
    from gimbal_ws.engine.run import run_engine

    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    traces = run_engine(config, record=bag, timings=timings)
    return timings["stepping_s"], traces, 0.0, time.perf_counter() - t0, None


def _graph_job(config: RunConfig, out_dir: Path, mode: str, loader: ThreadPoolExecutor, **kwargs):
    """In a worker thread: run through the graph; its recording is loaded by ``loader`` while the
    next run takes this one's place. Returns the loading's future (``_loaded`` finishes it)."""
    from gimbal_ws.graph.runner import run_graph

    t0 = time.perf_counter()
    result = run_graph(config, out_dir, mode=mode, **kwargs)
    return loader.submit(_loaded, result, mode, t0)


def _loaded(result, mode: str, t0: float):
    """In the loader thread: the run's job result, its recording loaded."""
    traces, load_s = _load(result.bag, mode)
    return result.wall_s, traces, load_s, time.perf_counter() - t0, result.extra.get("realtime")


PLAIN_PROGRESS_PERIOD_S = 5.0  # without a terminal: one progress line this often


class _Progress:
    """A progress bar on a terminal; elsewhere (a log, CI) one plain line every few seconds instead
    of hundreds of carriage-return updates."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.lock = threading.Lock()
        self.bar = None
        self.done: dict[str, int] = {}
        self.total = total
        self.plain = enabled and not sys.stderr.isatty()
        self.last_line = time.monotonic()
        if enabled and not self.plain:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="step", unit_scale=True, dynamic_ncols=True, leave=True)

    def update(self, key: str, k: int) -> None:
        with self.lock:
            delta = k - self.done.get(key, 0)
            if delta > 0:
                self.done[key] = k
                if self.bar is not None:
                    self.bar.update(delta)
                elif self.plain and time.monotonic() - self.last_line >= PLAIN_PROGRESS_PERIOD_S:
                    self.last_line = time.monotonic()
                    steps = sum(self.done.values())
                    print(f"progress: {steps}/{self.total} steps ({100 * steps / max(1, self.total):.0f} %)",
                          file=sys.stderr, flush=True)  # fmt: skip

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def execute(
    configs: list[RunConfig],
    out_dir: Path,
    *,
    engine: str = "graph",
    mode: str = "lockstep",
    jobs: int | None = None,
    composed: bool = False,
    localhost_only: bool = True,
    timeout: float = 5.0,
    executor: str = "events",
    show_progress: bool = True,
    keep_traces: bool = False,
    pin_cpus: bool = True,
    stop: RunStop | None = None,
    on_settled: Callable[[RunOutcome], None] | None = None,
) -> list[RunOutcome]:
    """Run every config; never raises for a failed run (its outcome carries the error).

    Each outcome is settled (its metrics computed, or its error) as its run ends, while the others
    go on; ``on_settled(outcome)`` is then called, in the order the runs end (the paper draws a
    figure once all its runs are settled).

    ``keep_traces``: keep each recording's loaded ``RunTraces`` in its outcome (for figures), so
    nothing loads a recording twice. ``stop`` (SIGINT/SIGTERM): running graphs stop and finalize
    their recordings, running engine runs finish, nothing more starts; those outcomes are marked
    ``interrupted``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for config in configs:
        if (out_dir / config.run_name).exists():
            raise UserError(f"{out_dir / config.run_name} exists: choose another --out or remove it")
    jobs = jobs or default_jobs()
    outcomes = [RunOutcome(c, out_dir / c.run_name) for c in configs]
    progress = _Progress(sum(c.n_steps for c in configs), show_progress)

    def progressed(outcome: RunOutcome) -> Callable[[int, int], None]:
        """A graph run's progress callback: the bar, and the step the outcome reached."""

        def report(k: int, _n: int) -> None:
            outcome.progressed = max(outcome.progressed, k)
            progress.update(outcome.config.run_name, k)

        return report

    if engine != "graph" and (jobs == 1 or len(configs) == 1):
        # In this process, one run after the other: a worker process would cost its start and
        # the traces' way back, for no parallelism. SIGINT: the running run finishes (as a worker
        # would), none more starts.
        for outcome in outcomes:
            if stop is not None and stop.requested.is_set():
                outcome.error, outcome.interrupted = "not started (interrupted)", True
                continue
            _settle(outcome, lambda c=outcome.config, b=outcome.bag: _engine_job(c, b), keep_traces)
            progress.update(outcome.config.run_name, outcome.config.n_steps)
            if on_settled is not None:
                on_settled(outcome)
        progress.close()
        return outcomes
    server: contextlib.AbstractContextManager = contextlib.nullcontext()
    # Graph runs: a run's slot is free once its graph has stopped; one thread loads the recordings.
    loader: contextlib.AbstractContextManager = contextlib.nullcontext()
    if engine == "graph":
        pool = ThreadPoolExecutor(max_workers=jobs)
        loader = ThreadPoolExecutor(max_workers=1, thread_name_prefix="load")
        from gimbal_ws.graph.spawner import serving, shared

        if shared() is None and not composed:  # composed: forked only from a command's server
            # One fork server for every run of the batch (gimbal_ws.graph.spawner), unless the command
            # already holds one: it imports what the nodes need once, while this process goes on;
            # each run's processes are its children and end with their run; it ends with the batch.
            (out_dir / "logs").mkdir(exist_ok=True)
            server = serving(out_dir / "logs" / "spawner.log")
    else:  # imported here: multiprocessing costs an engine command that runs in this process
        from concurrent.futures import ProcessPoolExecutor

        pool = ProcessPoolExecutor(max_workers=jobs, initializer=worker_init)
    futures: list[tuple[RunOutcome, Future]] = []
    with server, loader, pool:
        for outcome in outcomes:
            c = outcome.config
            if engine == "graph":
                fut = pool.submit(
                    _graph_job, c, out_dir, mode, loader, composed=composed, localhost_only=localhost_only,
                    timeout=timeout, executor=executor, pin_cpus=pin_cpus, stop=stop,
                    progress=progressed(outcome),
                )  # fmt: skip
            else:
                fut = pool.submit(_engine_job, c, outcome.bag)
            futures.append((outcome, fut))
        by_future = {fut: outcome for outcome, fut in futures}

        def settle(fut: Future) -> None:
            outcome = by_future[fut]
            if fut.cancelled():
                outcome.error, outcome.interrupted = "not started (interrupted)", True
            else:
                result = (lambda: fut.result().result()) if engine == "graph" else fut.result
                _settle(outcome, result, keep_traces)
                progress.update(outcome.config.run_name, outcome.config.n_steps)
            if on_settled is not None:
                on_settled(outcome)

        _wait_all(list(by_future), stop, settle)
    progress.close()
    return outcomes


def _settle(outcome: RunOutcome, result: Callable[[], tuple], keep_traces: bool) -> None:
    """Fill ``outcome`` from its job's ``result()`` (which raises what the run raised): timings,
    metrics and traces, or the error (a user's mistake, an interrupt, or a bug with its trace)."""
    from gimbal_ws.analysis.metrics import compute_metrics

    try:
        outcome.wall_s, traces, outcome.load_s, outcome.total_s, outcome.realtime = result()
        outcome.metrics = compute_metrics(traces)
        if keep_traces:
            outcome.traces = traces
    except RunInterrupted as exc:
        outcome.error, outcome.interrupted = str(exc), True
    except (RunFailed, UserError) as exc:
        outcome.error = str(exc)
    except Exception as exc:  # a bug, not a user mistake: keep the trace in the outcome
        outcome.error = f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"


def _wait_all(futures: list[Future], stop: RunStop | None, settle: Callable[[Future], None]) -> None:
    """Wait for every future, ``settle`` each once it is done (in the order they end; a cancelled
    one too); once a stop is requested, cancel those not started yet (running graph runs see the
    request themselves and stop their nodes)."""
    from concurrent.futures import FIRST_COMPLETED, wait

    pending = set(futures)
    order = {fut: i for i, fut in enumerate(futures)}
    cancelled = False
    while pending:
        done, pending = wait(pending, timeout=0.1, return_when=FIRST_COMPLETED)
        for fut in sorted(done, key=order.__getitem__):
            settle(fut)
        if stop is not None and stop.requested.is_set() and not cancelled:
            cancelled = True
            for fut in pending:
                fut.cancel()
