"""The search: Optuna over a tune file's parameters (TPE, or CMA-ES), its trials stored in
OUT/tune.db (Optuna's RDB storage, SQLite), one trial at a time in this process (one worker) or on
Dask workers sharing the study through optuna-integration's DaskStorage.

Determinism: trial slot k (the k-th trial to finish) is proposed by a sampler seeded from
(seed, k) over the trials finished before it. With one worker the same seed gives the same trials;
an interrupted tuning resumed gives the same trials as one that was not (the interrupted trial is
marked failed and its slot proposed again).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

from gimbal_ws.common.errors import RunFailed, UserError
from gimbal_ws.tune.evaluate import TrialResult, evaluate, starting_values
from gimbal_ws.tune.spec import Range, Tune

STORAGE = "tune.db"
SLOT = "slot"  # user attribute: the trial's slot
RESULT = "result"  # user attribute: the TrialResult as JSON-able data (set once the trial ran)


def storage_url(out: Path) -> str:
    return f"sqlite:///{(out / STORAGE).resolve()}"


def slot_seed(seed: int, slot: int) -> int:
    import numpy as np

    return int(np.random.SeedSequence(seed, spawn_key=(slot,)).generate_state(1)[0])


def make_sampler(tune: Tune, slot: int) -> Any:
    import optuna

    seed = slot_seed(tune.seed, slot)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        if tune.sampler == "cmaes":
            return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
        return optuna.samplers.TPESampler(seed=seed, multivariate=True, constant_liar=True)


def suggest(trial: Any, key: str, rng: Range) -> Any:
    if rng.choices is not None:
        return trial.suggest_categorical(key, rng.choices)
    if rng.int:
        step = int(rng.step) if rng.step else 1
        return trial.suggest_int(key, int(rng.low), int(rng.high), step=step, log=rng.log)
    return trial.suggest_float(key, rng.low, rng.high, log=rng.log, step=rng.step)


def result_data(res: TrialResult) -> dict[str, Any]:
    data = asdict(res)
    data["objective"] = None if math.isnan(res.objective) else res.objective
    data["feasible"] = res.feasible
    return data


def result_of(data: dict[str, Any]) -> TrialResult:
    """The TrialResult a trial stored (``result_data``)."""
    objective = math.nan if data["objective"] is None else data["objective"]
    return TrialResult(objective, data["metrics"], data["margins"], data["violations"], data["params"],
                       data["error"])  # fmt: skip


def is_start_trial(trial: Any, start: dict[str, Any]) -> bool:
    """Whether ``trial`` is slot 0 run with the starting values ``start`` (``start_values``)."""
    return trial.user_attrs[SLOT] == 0 and trial.user_attrs[RESULT]["params"] == start


def start_result(tune: Tune, trials: list[Any]) -> TrialResult:
    """The starting values' result: trial 0's when they ran as trial 0, else evaluated here."""
    values = starting_values(tune)
    if _as_start_trial(tune, values) is not None:
        for t in finished(trials):
            if is_start_trial(t, values):
                return result_of(t.user_attrs[RESULT])
    return evaluate(tune, values)


def run_trial(tune: Tune, storage: Any, slot: int) -> tuple[int, float | None, bool]:
    """Ask the study for slot ``slot``'s parameters, run them, tell the result; (slot, value, feasible).
    An infeasible trial is complete with its constraints set (TPE); CMA-ES has no constraints, so
    there it is pruned (CMA-ES samples again in its place)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.ERROR)  # on a worker too: the progress bar says it
    study = optuna.load_study(study_name=tune.name, storage=storage, sampler=make_sampler(tune, slot))
    holder: dict[str, TrialResult] = {}

    def objective(trial: Any) -> float:
        params = {key: suggest(trial, key, rng) for key, rng in tune.parameters.items()}
        res = evaluate(tune, params)
        holder["r"] = res
        trial.set_user_attr(SLOT, slot)
        for name, value in res.violations.items():  # Optuna's constraints: feasible when all <= 0
            trial.set_constraint(name, value)
        trial.set_user_attr(RESULT, result_data(res))
        if tune.sampler == "cmaes" and not res.feasible:
            raise optuna.TrialPruned()
        return res.objective  # NaN (a run failed): Optuna marks the trial failed

    with warnings.catch_warnings():  # CMA-ES: "constraints set, but not used" (it prunes instead)
        warnings.simplefilter("ignore", UserWarning)
        study.optimize(objective, n_trials=1, catch=())
    res = holder["r"]
    return slot, (None if math.isnan(res.objective) else res.objective), res.feasible


def finished(trials: list[Any]) -> list[Any]:
    """The trials that ran to the end (complete, pruned, or failed with a result), by slot."""
    done = [t for t in trials if RESULT in t.user_attrs and t.state.is_finished()]
    return sorted(done, key=lambda t: t.user_attrs[SLOT])


def best(trials: list[Any], direction: str) -> Any | None:
    """The best feasible trial (the first of equals), or None."""
    results = [(t, t.user_attrs[RESULT]) for t in finished(trials)]
    ok = [t for t, r in results if r["feasible"] and r["objective"] is not None]
    if not ok:
        return None
    sign = 1.0 if direction == "minimize" else -1.0
    return min(ok, key=lambda t: (sign * t.user_attrs[RESULT]["objective"], t.user_attrs[SLOT]))


def _open(tune: Tune, storage: Any, resume: bool, where: Path) -> Any:
    """The study in ``storage``: created, or (``resume``) loaded and checked to be this tuning's;
    trials left running by an interrupted run are marked failed. Slot 0 is the starting values
    (enqueued while it has not run) when the tune file asks for it and they lie in the ranges."""
    import optuna

    names = [s.study_name for s in optuna.get_all_study_summaries(storage)]
    if tune.name not in names:
        study = optuna.create_study(study_name=tune.name, storage=storage, direction=tune.direction)
        study.set_user_attr("fingerprint", tune.fingerprint)
        study.set_user_attr("seed", tune.seed)
        study.set_user_attr("sampler", tune.sampler)
    else:
        study = _reopen(tune, storage, resume, where)
    start = start_values(tune)
    if start is not None and not any(t.user_attrs.get(SLOT) == 0 for t in finished(study.get_trials())):
        study.enqueue_trial(start, user_attrs={SLOT: 0})
    return study


def start_values(tune: Tune) -> dict[str, Any] | None:
    """The scenario's starting values (``starting_values``) as slot 0's parameters, or None."""
    return _as_start_trial(tune, starting_values(tune)) if tune.start_trial else None


def _as_start_trial(tune: Tune, values: dict[str, Any]) -> dict[str, Any] | None:
    """The starting ``values`` as slot 0's parameters, or None (not asked for, or outside the ranges)."""
    if not tune.start_trial:
        return None
    return values if all(tune.parameters[k].holds(v) for k, v in values.items()) else None


def _reopen(tune: Tune, storage: Any, resume: bool, where: Path) -> Any:
    import optuna
    from optuna.trial import TrialState

    study = optuna.load_study(study_name=tune.name, storage=storage)
    got = study.user_attrs
    if not resume:
        raise UserError(f"{where}: holds the tuning '{tune.name}': --resume to continue it, or another --out")
    if got.get("fingerprint") != tune.fingerprint:
        raise UserError(f"{where}: holds '{tune.name}' from another tune file (or this one before an edit): "
                        "remove it or choose another --out")  # fmt: skip
    if got.get("seed") != tune.seed or got.get("sampler") != tune.sampler:
        raise UserError(f"{where}: was tuned with seed {got.get('seed')} and sampler {got.get('sampler')}: "
                        "resume with the same --seed")  # fmt: skip
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING, TrialState.WAITING)):
        storage.set_trial_state_values(t._trial_id, TrialState.FAIL)  # interrupted (or queued) then
    return study


def optimize(
    tune: Tune,
    out: Path,
    trials: int,
    workers: int = 1,
    scheduler: str | None = None,
    resume: bool = False,
    progress: Callable[[int, int, Any], None] | None = None,
    report: Callable[[Any, int], None] | None = None,
) -> None:
    """Run the tuning until ``trials`` trials have finished; ``progress(done, total, best value)``
    after each; ``report(study, ran)`` at the end (``ran``: the trials this call ran), while the
    storage is open (it writes the outputs)."""
    import optuna

    if workers < 1:
        raise UserError("--workers must be at least 1")
    out.mkdir(parents=True, exist_ok=True)
    db = out / STORAGE
    if resume and not db.exists():
        raise UserError(f"--resume: {out} holds no tuning ({STORAGE} is missing)")
    if db.exists() and not resume:
        raise UserError(f"{out}: holds a tuning ({STORAGE}): --resume to continue it, or another --out")
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    if scheduler is None and workers == 1:
        storage = optuna.storages.RDBStorage(storage_url(out))
        study = _open(tune, storage, resume, out)
        ran = _sequential(tune, storage, study, trials, progress)
        if report:
            report(optuna.load_study(study_name=tune.name, storage=storage), ran)
        return
    from gimbal_ws.study.cluster import dask_client

    with dask_client(workers, scheduler) as client:
        from optuna_integration import DaskStorage

        storage = DaskStorage(storage_url(out), client=client)
        study = _open(tune, storage, resume, out)
        ran = _parallel(tune, client, storage, study, trials, progress)
        if report:
            report(study, ran)


def _state(study: Any, direction: str, trials: int) -> tuple[int, list[int], Any]:
    """(trials finished, the slots still to run, the best feasible value so far)."""
    done = finished(study.get_trials(deepcopy=False))
    taken = {t.user_attrs[SLOT] for t in done}
    todo = [s for s in range(trials + len(taken)) if s not in taken][: max(0, trials - len(done))]
    b = best(done, direction)
    return len(done), todo, (None if b is None else b.user_attrs[RESULT]["objective"])


def _better(a: float | None, b: float | None, direction: str) -> float | None:
    if a is None or b is None:
        return b if a is None else a
    return min(a, b) if direction == "minimize" else max(a, b)


def _sequential(tune: Tune, storage: Any, study: Any, trials: int, progress) -> int:
    done, todo, best_value = _state(study, tune.direction, trials)
    if progress:
        progress(done, trials, best_value)
    for slot in todo:
        _, value, feasible = run_trial(tune, storage, slot)
        done += 1
        best_value = _better(best_value, value if feasible else None, tune.direction)
        if progress:
            progress(done, trials, best_value)
    return len(todo)


def _parallel(tune: Tune, client: Any, storage: Any, study: Any, trials: int, progress) -> int:
    """As many trials in flight as the cluster has workers; a new one starts as one finishes."""
    from distributed import as_completed

    done, todo, best_value = _state(study, tune.direction, trials)
    if progress:
        progress(done, trials, best_value)
    n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    remote = client.scatter(tune, broadcast=True)
    slots = iter(todo)
    pending = as_completed()
    for slot in [s for _, s in zip(range(n_workers), slots, strict=False)]:
        pending.add(client.submit(run_trial, remote, storage, slot, pure=False))
    for fut in pending:
        try:
            _, value, feasible = fut.result()
        except Exception as exc:
            raise RunFailed(f"a trial failed on a worker: {type(exc).__name__}: {exc}") from exc
        done += 1
        best_value = _better(best_value, value if feasible else None, tune.direction)
        if progress:
            progress(done, trials, best_value)
        nxt = next(slots, None)
        if nxt is not None:
            pending.add(client.submit(run_trial, remote, storage, nxt, pure=False))
    return len(todo)
