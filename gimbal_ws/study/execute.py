"""Running a study: runs in chunks, in-process or on Dask distributed, results appended per finished
chunk (so an interrupted study resumes), one row per run and loop.

A run's row depends only on the study and the run's index (its seeds derive from the study seed and
the index: gimbal_ws.study.spec.Study.run_seed), never on the chunking, the workers or the scheduler.
Each worker process keeps the parsed base scenario and the compiled loop (numba, loaded once per
process) across its chunks.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from gimbal_common.names import CHANNELS

from gimbal_ws.analysis.metrics import CHANNEL_METRICS
from gimbal_ws.common.errors import RunFailed, UserError
from gimbal_ws.study.spec import Study

PARTIAL = "partial"  # DIR/partial/: study.json and one parquet file per finished chunk
_BASES: dict[str, tuple[Any, dict]] = {}  # per process: study fingerprint -> parsed base scenario


def metric_columns() -> list[str]:
    return [f"{ch}.{m}" for ch in CHANNELS for m in CHANNEL_METRICS]


def columns(study: Study) -> list[str]:
    return ["run", "loop", "seed", *study.keys, *metric_columns(), "status", "error"]


def _base(study: Study) -> tuple[Any, dict]:
    from gimbal_ws.scenario.loader import parse_scenario_text

    got = _BASES.get(study.fingerprint)
    if got is None:
        got = _BASES[study.fingerprint] = parse_scenario_text(study.scenario_text, str(study.scenario_path))
    return got


_SCENARIOS: dict[tuple, Any] = {}  # per process: (fingerprint, field settings) -> Scenario
_SEED_KEYS = ("seeds.gyro", "seeds.pickoff")


def run_scenario(study: Study, index: int, full: bool = False):
    """(run seed, varied values in SI, the run's Scenario) of run ``index``; a value the scenario's
    fields refuse raises UserError (the run's status is then 'invalid'); the parameters' own rules
    are checked where the run's parameter objects are built (``run_configs``).

    The scenario is validated whole once per process for each distinct set of field settings (in a
    parameter Monte Carlo: once); a run then only sets its parameters (their names and types were
    checked when the study loaded, with every grid value or each distribution's centre) and seeds:
    the same values as validating the whole file with every setting (``full=True`` does that)."""
    from gimbal_ws.scenario import overrides as ovr
    from gimbal_ws.scenario import settings as st

    run_seed, settings, values = study.run_settings(index)
    if full:
        return run_seed, values, _load_full(study, settings)
    fields = [s for s in settings if not st.is_parameter(s.key) and s.key not in _SEED_KEYS]
    params = [s for s in settings if st.is_parameter(s.key)]
    key = (study.fingerprint, tuple((s.key, repr(s.value)) for s in fields))
    base = _SCENARIOS.get(key)
    if base is None:
        base = _SCENARIOS[key] = _load_full(study, fields)
    seeds = {s.key.split(".")[1]: s.value for s in settings if s.key in _SEED_KEYS}
    spec = base.spec.model_copy(update={"seeds": base.spec.seeds.model_copy(update=seeds)})
    overrides = {k: dict(v) for k, v in base.overrides.items()}
    rechecked = set()  # sections given a preset (expanded as the loader does) or a quantity with its unit
    try:
        for s in params:
            path = st.data_path(s.key)
            section, name = str(path[1]), str(path[2])
            value = s.value
            if len(path) == 4:
                current = overrides[section].get(name)
                current = list(current if current is not None else st.default_value(section, name))
                current[int(path[3])] = value
                value = current
            overrides[section][name] = value
            if name == PRESET or st.parameter_unit(s.key) is not None:
                rechecked.add(section)
        for section in rechecked:
            flat = {n: (v, ("overrides", section, n)) for n, v in overrides[section].items()}
            varied = {str(st.data_path(s.key)[2]) for s in params if str(st.data_path(s.key)[1]) == section}
            resolved = frozenset(base.overrides[section]) - varied  # the base's quantities are converted
            overrides[section] = ovr.check_section(section, flat, resolved)
    except (ovr.OverrideError, TypeError, IndexError, ValueError):
        return run_seed, values, _load_full(study, settings)  # raises the error with file and line
    spec = spec.model_copy(update={"overrides": spec.overrides.model_copy(update=overrides)})
    return run_seed, values, dataclasses.replace(base, spec=spec, overrides=overrides)


PRESET = "preset"  # a section's preset name (gimbal_sensors.grades.PRESET_KEY)


def run_configs(study: Study, index: int, scenario) -> list:
    """Each loop's RunConfig of run ``index``, its parameter objects built, which checks the
    parameters' rules (they are memoized: the run then uses these very objects). A refusal raises
    UserError, with the study file's line when the whole scenario refuses the run's values (e.g. an
    inertia breaking the triangle inequality)."""
    from gimbal_ws.rundata.runconfig import from_scenario

    configs = [from_scenario(scenario, loop) for loop in study.loops]
    try:
        for config in configs:
            config.core_objects()
    except UserError:
        _load_full(study, study.run_settings(index)[1])  # the refusal with its file and line
        raise
    return configs


def _load_full(study: Study, settings: list):
    from gimbal_ws.scenario.loader import load_scenario_data

    data, lines = _base(study)
    return load_scenario_data(
        data, lines, study.scenario_text, str(study.scenario_path), study.scenario_path.parent,
        study.scenario_path, settings=settings,
    )  # fmt: skip


def metric_row(metrics: list[dict[str, Any]]) -> dict[str, float]:
    """``<channel>.<metric>`` of compute_metrics' rows (NaN for channels not judged)."""
    out = {c: math.nan for c in metric_columns()}
    for m in metrics:
        for name in CHANNEL_METRICS:
            v = m.get(name)
            out[f"{m['channel']}.{name}"] = float(v) if isinstance(v, int | float) else math.nan
    return out


def evaluate(study: Study, index: int, record: Path | None = None) -> list[dict[str, Any]]:
    """The rows of run ``index`` (one per loop) on the compiled engine, metrics computed in memory
    by gimbal_ws.analysis.metrics (``record``: also write each loop's recording under this directory)."""
    from gimbal_ws.analysis.metrics import compute_metrics
    from gimbal_ws.engine.run import run_engine

    try:
        run_seed, values, scenario = run_scenario(study, index, full=record is not None)
        configs = run_configs(study, index, scenario)
    except UserError as exc:
        return _rows_of(study, index, "invalid", str(exc))
    except (ArithmeticError, ValueError, RuntimeError) as exc:  # a run that could not be set up
        return _rows_of(study, index, "failed", f"{type(exc).__name__}: {exc}")
    rows = []
    for loop, config in zip(study.loops, configs, strict=True):
        try:
            bag = None if record is None else record / config.run_name
            traces = run_engine(config, record=bag)
            rows.append(_row(index, loop, run_seed, values, metric_row(compute_metrics(traces)), "ok", ""))
        except UserError as exc:
            rows.append(_row(index, loop, run_seed, values, {}, "invalid", str(exc)))
        except (ArithmeticError, ValueError, RuntimeError) as exc:  # a run that blew up
            rows.append(_row(index, loop, run_seed, values, {}, "failed", f"{type(exc).__name__}: {exc}"))
    return rows


def _rows_of(study: Study, index: int, status: str, error: str) -> list[dict[str, Any]]:
    """The rows of a run that did not run (``status`` 'invalid' or 'failed', ``error`` why)."""
    run_seed, _, _, _ = study.run_seed(index)
    _, _, values = study.run_settings(index)
    return [_row(index, loop, run_seed, values, {}, status, error) for loop in study.loops]


def _row(index, loop, seed, values, metrics, status, error) -> dict[str, Any]:
    row: dict[str, Any] = {"run": index, "loop": loop, "seed": seed, **values}
    row.update({c: metrics.get(c, math.nan) for c in metric_columns()})
    row.update(status=status, error=error)
    return row


def run_chunk(study: Study, indices: list[int]) -> list[dict[str, Any]]:
    """The rows of a chunk of runs."""
    rows: list[dict[str, Any]] = []
    for i in indices:
        rows.extend(evaluate(study, i))
    return rows


def chunk_file(study: Study, indices: list[int]) -> bytes:
    """A chunk of runs as the bytes of its Parquet file (the unit of work sent to a worker, which
    builds the file too: the client only writes it). Built by pyarrow from the rows' columns (a
    worker need not import pandas: 0.2-0.3 s of CPU before its first chunk); ``Partial.frame``
    reads them as the frame pandas would have made of the rows."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = run_chunk(study, indices)
    table = pa.table({c: _arrow_column([row[c] for row in rows]) for c in columns(study)})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return sink.getvalue().to_pybytes()


def _arrow_column(values: list):
    """A column of a chunk's table, typed as pandas types a column of these values (text as the
    large strings pandas writes, so a chunk of an earlier interrupted run joins the others); built
    from its buffers: ``pyarrow.array`` of a list imports pandas, to check whether it is a pandas
    object (0.2-0.3 s of CPU in a worker). Other values are typed by pandas itself."""
    import numpy as np
    import pyarrow as pa

    n = len(values)
    if all(isinstance(v, str) for v in values):
        data = [v.encode() for v in values]
        offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum([len(b) for b in data], out=offsets[1:])
        buffers = [None, pa.py_buffer(offsets), pa.py_buffer(b"".join(data))]
        return pa.Array.from_buffers(pa.large_string(), n, buffers)
    numbers = all(
        not isinstance(v, bool | np.bool_) and (not isinstance(v, int | np.integer) or -(2**63) <= v < 2**63)
        for v in values
    )  # no flag, every integer an int64
    if numbers and all(isinstance(v, int | np.integer) for v in values):
        return pa.Array.from_buffers(pa.int64(), n, [None, pa.py_buffer(np.asarray(values, dtype=np.int64))])
    if numbers and all(isinstance(v, int | float | np.integer | np.floating) for v in values):
        return pa.Array.from_buffers(pa.float64(), n, [None, pa.py_buffer(np.asarray(values, dtype=float))])
    import pandas as pd

    return pa.array(pd.Series(values), from_pandas=True)


def evaluate_graph(study: Study, indices: list[int], out: Path, timeout: float = 5.0) -> list[dict[str, Any]]:
    """Runs through the ROS 2 node graph, its nodes composed in one process (recorded under
    out/graph/run_<i>; metrics from the recordings, as ``gimbal-ws run`` computes them)."""
    from gimbal_ws.batch.runs import execute

    rows = []
    for i in indices:
        try:
            run_seed, values, scenario = run_scenario(study, i)
            configs = run_configs(study, i, scenario)
        except UserError as exc:
            rows += _rows_of(study, i, "invalid", str(exc))
            continue
        outcomes = execute(configs, out / "graph" / f"run_{i}", engine="graph", jobs=1, timeout=timeout,
                           composed=True, show_progress=False)  # fmt: skip
        for lp, o in zip(study.loops, outcomes, strict=True):
            if o.ok:
                rows.append(_row(i, lp, run_seed, values, metric_row(o.metrics), "ok", ""))
            else:
                rows.append(_row(i, lp, run_seed, values, {}, "failed", o.error.splitlines()[0]))
    return rows


# --- partial results and resume ---------------------------------------------------------------


def chunk_size(n_runs: int, workers: int) -> int:
    """Runs per chunk: small enough to balance ``workers`` and lose little on an interrupt."""
    return max(1, min(25, math.ceil(n_runs / max(1, 16 * workers))))


TAIL_CHUNKS = 4  # the last this many chunks' runs go in chunks of a quarter of the size


def chunks(n_runs: int, size: int, tail_chunks: int = TAIL_CHUNKS) -> list[list[int]]:
    """Runs 0..n_runs-1 in chunks of ``size``, the last ``tail_chunks * size`` runs in chunks of a
    quarter of it (at least one run), so that the workers' last chunks end close together: none
    waits long for another's. Depends on these numbers only (a resumed study keeps them)."""
    tail = max(0, n_runs - tail_chunks * size)
    small = max(1, size // 4)
    head = [list(range(a, min(tail, a + size))) for a in range(0, tail, size)]
    return head + [list(range(a, min(n_runs, a + small))) for a in range(tail, n_runs, small)]


class Partial:
    """DIR/partial/: ``study.json`` (fingerprint, run count, chunking) and ``chunk-<first>.parquet``
    per finished chunk (written to a temporary name, then renamed: a chunk file is whole or absent)."""

    def __init__(self, out: Path, study: Study, size: int) -> None:
        self.dir = out / PARTIAL
        self.study = study
        self.written: dict[int, bytes] = {}  # the chunk files this run wrote, by first run
        meta = self.dir / "study.json"
        want = {"fingerprint": study.fingerprint, "runs": study.n_runs, "loops": study.loops}
        if meta.is_file():
            got = json.loads(meta.read_text())
            if {k: got.get(k) for k in want} != want:
                raise UserError(
                    f"{out}: holds partial results of another study (or of this file before an edit): "
                    "remove it or choose another --out"
                )
            size, tail = int(got["chunk_size"]), int(got.get("tail_chunks", 0))
        else:
            tail = TAIL_CHUNKS
            self.dir.mkdir(parents=True, exist_ok=True)
            meta.write_text(json.dumps({**want, "chunk_size": size, "tail_chunks": tail}, indent=2) + "\n")
        self.size, self.tail_chunks = size, tail

    def chunks(self) -> list[list[int]]:
        """The study's chunks (``chunks`` of the size and tail fixed at the first start)."""
        return chunks(self.study.n_runs, self.size, self.tail_chunks)

    def done(self) -> set[int]:
        """First run index of each finished chunk."""
        return {int(p.stem.split("-")[1]) for p in self.dir.glob("chunk-*.parquet")}

    def write(self, first: int, data: bytes) -> None:
        """The chunk from run ``first`` on: its Parquet file's bytes (``chunk_file``)."""
        tmp = self.dir / f".chunk-{first:08d}.parquet.tmp"
        tmp.write_bytes(data)
        os.replace(tmp, self.dir / f"chunk-{first:08d}.parquet")
        self.written[first] = data

    def frame(self):
        """Every chunk's rows, by run and loop: those written by this run from memory, those of an
        earlier (interrupted) run read back, in one Arrow table (one conversion to pandas)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        tables = []
        for path in sorted(self.dir.glob("chunk-*.parquet")):
            data = self.written.get(int(path.stem.split("-")[1]))
            # one file's reader, in this thread: a third of read_table's CPU for a small file
            with pq.ParquetFile(path if data is None else pa.BufferReader(data)) as source:
                tables.append(source.read(use_threads=False))
        frame = pa.concat_tables(tables, promote_options="default").to_pandas()
        order = {lp: i for i, lp in enumerate(self.study.loops)}
        frame = frame.sort_values(["run", "loop"], key=lambda s: s.map(order) if s.name == "loop" else s)
        return frame.reset_index(drop=True)[columns(self.study)]


# --- drivers ------------------------------------------------------------------------------------


Offload = Callable[..., Callable[[], Any]]  # offload(fn, *args): fn(*args) somewhere; call for its result


def here(fn: Callable[..., Any], *args: Any) -> Callable[[], Any]:
    """``fn(*args)`` in this process, when its result is asked for."""
    return lambda: fn(*args)


def run_study(
    study: Study,
    out: Path,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    stop_after: int | None = None,
    meanwhile: Callable[[], None] | None = None,
    finish: Callable[[Any, Offload], Any] | None = None,
):
    """Run every run not yet done under ``out``; return the full results frame (None when
    ``stop_after`` chunks were done and some remain: used by the resume test).

    ``meanwhile(offload)``: once the runs are under way on a cluster, what would otherwise be done
    after them (imports, in the worker that ``finish`` offloads to; what it returns is kept until
    the cluster closes). ``finish(frame, offload)``: what follows the runs, while the cluster is
    still up; ``offload(fn, *args)`` runs ``fn`` in one worker process (this process's own worker
    is left to this work), or here if there is none; run_study returns finish's result."""
    from gimbal_ws.study.cluster import local_workers

    workers = local_workers(workers, scheduler)
    part = Partial(out, study, chunk_size(study.n_runs, workers or 8))
    done = part.done()
    todo = [c for c in part.chunks() if c[0] not in done]
    total, finished = study.n_runs, study.n_runs - sum(len(c) for c in todo)
    if progress:
        progress(finished, total)
    if stop_after is not None:
        todo = todo[:stop_after]
    with contextlib.ExitStack() as scope:
        if (scheduler is None and workers == 1) or not todo:
            offload, results = here, ((c, chunk_file(study, c)) for c in todo)
        else:
            offload, results = scope.enter_context(_on_dask(study, todo, workers, scheduler, meanwhile))
        for c, data in results:
            part.write(c[0], data)
            finished += len(c)
            if progress:
                progress(finished, total)
        if finished < total:
            return None
        frame = part.frame()
        return frame if finish is None else finish(frame, offload)


@contextlib.contextmanager
def _on_dask(study: Study, todo: list[list[int]], workers: int, scheduler: str | None, meanwhile) -> Iterator:
    """(offload to the cluster's worker processes, (chunk, its Parquet file's bytes) as chunks
    finish) on a local cluster of ``workers`` or at ``scheduler``, for the context's life."""
    from gimbal_ws.study.cluster import dask_client, elsewhere

    with dask_client(workers, scheduler, here=scheduler is None) as client:
        remote = client.scatter(study, broadcast=True)
        futures = {client.submit(chunk_file, remote, c, pure=False): c for c in todo}
        offload = elsewhere(client, local=scheduler is None)
        started = None if meanwhile is None else meanwhile(offload)
        try:
            yield offload, _as_finished(futures)
        finally:
            del started  # kept until here: a future dropped is a task cancelled


def _as_finished(futures: dict) -> Iterator[tuple[list[int], bytes]]:
    from distributed import as_completed

    for fut in as_completed(futures):
        try:
            data = fut.result()
        except Exception as exc:
            raise RunFailed(f"a chunk of runs failed on a worker: {type(exc).__name__}: {exc}") from exc
        yield futures[fut], data


def write_results(frame, out: Path) -> tuple[Path, Path]:
    """results.parquet and results.csv, then drop the partial files."""
    import shutil

    pq, csv = out / "results.parquet", out / "results.csv"
    frame.to_parquet(pq, index=False)
    frame.to_csv(csv, index=False)
    shutil.rmtree(out / PARTIAL, ignore_errors=True)
    return pq, csv


def timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    t0 = time.perf_counter()
    return fn(), time.perf_counter() - t0
