"""The paper command's side work, in a process of its own beside the runs: the linear analysis
(python-control, which imports scipy and matplotlib: seconds of CPU) and each figure as soon as
the last of its runs is settled, so that only the last figures are left when the last run ends.

The process is a fresh interpreter (``spawn``, never a fork of the runner, which has threads),
started when the first run is settled: not before, so that its imports do not compete with the fork
server's and the first runs' start-up, and an engine paper's worker processes are forked from the
runner (at its first run) before the side work's pool has started its thread. It ends with the paper
(``close``), and with the runner if the runner dies (``gimbal_ws.batch.runs.worker_init``). A figure is
drawn from the runs' traces as the batch loaded them (each recording is loaded once, in the runner)
and is drawn again if the outcomes the paper ends with differ from those it was drawn from.
"""

from __future__ import annotations

from collections.abc import Iterable
from concurrent.futures import Future
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gimbal_common.names import LOOPS

from gimbal_ws.report.figure_specs import PAPER_FIGURES, FigureSpec

if TYPE_CHECKING:
    from gimbal_ws.batch.runs import RunOutcome

Key = tuple[str, str]  # (scenario, loop)


def _analysis(config: Any) -> dict[str, Any]:
    """In the side process: the report's linear analysis."""
    from gimbal_ws.analysis.linear import paper_analysis

    return paper_analysis(config)


def _figure(spec: FigureSpec, runs: dict, out: Path, failed: dict[Key, str], note: str) -> Path:
    """In the side process: draw one figure."""
    from gimbal_ws.report.paper_figures import plot_figure

    return plot_figure(spec, runs, out, failed, note)


def _side_init() -> None:
    """The side process's start: tied to the runner (``worker_init``); at its exit, once the pool has
    told it to stop (every result already sent back), it leaves without the interpreter's teardown of
    matplotlib, scipy and python-control, which took 0.17 s of the paper's end on a quiet machine
    and 0.5-0.9 s on a loaded one."""
    import atexit

    from gimbal_common.process_exit import leave_now

    from gimbal_ws.batch.runs import worker_init

    worker_init()
    atexit.register(leave_now, 0)


def _keys(spec: FigureSpec) -> set[Key]:
    return {(s, lp) for s in spec.scenarios for lp in LOOPS}


class SideWork:
    """The side process of one paper: ``settled(outcome)`` as each run is settled (the batch's
    ``on_settled``), then ``figures(outcomes)`` and ``analysis()``; ``close()`` in any case."""

    def __init__(self, out: Path, planned: Iterable[Key], analysis_config: Any, note: str = "") -> None:
        self.out, self.note = Path(out), note
        self.planned = set(planned)
        self.outcomes: dict[Key, RunOutcome] = {}
        self._drawn: dict[str, tuple[frozenset, frozenset]] = {}  # figure -> the inputs it was drawn from
        self._figures: dict[str, Future] = {}
        self._config = analysis_config
        self._pool: Any = None
        self._analysis: Future | None = None

    def _start(self) -> None:
        """The process, and its first task: the linear analysis (its imports are most of it)."""
        if self._pool is not None:
            return
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self._pool = ProcessPoolExecutor(
            max_workers=1, mp_context=multiprocessing.get_context("spawn"), initializer=_side_init
        )
        self._analysis = self._pool.submit(_analysis, self._config)

    def _inputs(self, spec: FigureSpec) -> tuple[dict, dict[Key, str]] | None:
        """The runs and failures a figure is drawn from, once every run of it in this paper is
        settled; None before, or if the paper has none of its runs."""
        mine = _keys(spec) & self.planned
        if not mine or not mine <= set(self.outcomes):
            return None
        runs = {k: self.outcomes[k].traces for k in mine if self.outcomes[k].ok}
        failed = {k: self.outcomes[k].error or "" for k in mine if not self.outcomes[k].ok}
        return {k: tr for k, tr in runs.items() if tr is not None}, failed

    def _draw(self, spec: FigureSpec) -> None:
        inputs = self._inputs(spec)
        if inputs is None:
            return
        runs, failed = inputs
        signature = (frozenset(runs), frozenset(failed.items()))
        if self._drawn.get(spec.number) == signature:
            return
        self._drawn[spec.number] = signature
        self._start()
        path = self.out / spec.filename
        self._figures[spec.number] = self._pool.submit(_figure, spec, runs, path, failed, self.note)

    def settled(self, outcome: RunOutcome) -> None:
        """One run is settled: draw each figure whose runs are now all settled."""
        key = (outcome.config.scenario, outcome.config.loop)
        self.outcomes[key] = outcome
        self._start()
        for spec in PAPER_FIGURES:
            if key in _keys(spec):
                self._draw(spec)

    def figures(self, outcomes: Iterable[RunOutcome]) -> list[tuple[FigureSpec, Path]]:
        """Every figure of these (final) outcomes, drawn (again, where they differ from those it was
        drawn from); (spec, path) pairs in the paper's order."""
        self.outcomes = {(o.config.scenario, o.config.loop): o for o in outcomes}
        for spec in PAPER_FIGURES:
            self._draw(spec)
        drawn = [(spec, self._figures[spec.number]) for spec in PAPER_FIGURES if spec.number in self._figures]
        return [(spec, fut.result()) for spec, fut in drawn]

    def analysis(self) -> dict[str, Any]:
        self._start()
        return self._analysis.result()  # type: ignore[union-attr]

    def close(self, abort: bool = False) -> None:
        """End the side process: what it has not started is cancelled; ``abort`` (an interrupted
        paper): what it is doing too (the process is terminated)."""
        if self._pool is None:
            return
        if abort:
            # ProcessPoolExecutor has no public way to stop a running call: its worker, by hand.
            for process in list((getattr(self._pool, "_processes", None) or {}).values()):
                process.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)
