"""gimbal-ws tune: search the parameters of a tune file with Optuna on the in-process engine, under
spec limits and stability-margin constraints; best.yaml, trials.csv, plots, report.md
(docs/tuning.md)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from gimbal_ws.commands import options as opt
from gimbal_ws.commands.argtypes import positive_int

HELP = "tune loop parameters against an objective and constraints (Optuna; docs/tuning.md)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("tune", type=Path, help="tune YAML file (docs/tuning.md; examples studies/*tune*.yaml)")
    p.add_argument("--trials", type=positive_int, help="trials in all (default: the file's trials:)")
    p.add_argument(
        "--workers", type=positive_int, default=1,
        help="worker processes of a local Dask cluster (default 1: in this process, reproducible)",
    )  # fmt: skip
    p.add_argument(
        "--scheduler", metavar="ADDRESS",
        help="run the trials on an existing Dask cluster (tcp://HOST:PORT): they share the study there",
    )  # fmt: skip
    p.add_argument("--resume", action="store_true", help="continue the tuning stored in --out (tune.db)")
    opt.add_out(p, "output directory (default tune_out/<name>)")
    p.add_argument("--seed", type=int, help="the sampler's seed (default: the file's seed:)")
    opt.add_no_progress(p)


def _progress_bar(enabled: bool, name: str):
    """(callback, close): a tqdm bar of trials with the best feasible value so far."""
    if not enabled:
        return None, lambda: None
    from tqdm import tqdm

    bar: dict = {}

    def show(done: int, total: int, best: float | None) -> None:
        if "b" not in bar:
            bar["b"] = tqdm(total=total, initial=done, desc=name, unit="trial", dynamic_ncols=True)
        b = bar["b"]
        b.update(done - b.n)
        b.set_postfix_str(f"best {best:.5g}" if best is not None else "no feasible trial yet")

    return show, lambda: bar["b"].close() if "b" in bar else None


def run(args: argparse.Namespace) -> int:
    import dataclasses

    from gimbal_ws.common.errors import UserError
    from gimbal_ws.tune import search
    from gimbal_ws.tune.outputs import write_outputs
    from gimbal_ws.tune.spec import load_tune

    tune = load_tune(args.tune)
    if args.seed is not None:
        if args.seed < 0:
            raise UserError(f"--seed {args.seed}: expected an integer >= 0")
        tune = dataclasses.replace(tune, seed=args.seed)
    trials = args.trials or tune.trials
    out = args.out or Path("tune_out") / tune.name
    show, close = _progress_bar(not args.no_progress, tune.name)
    written: dict = {}
    t0 = time.perf_counter()

    def report(study, ran: int) -> None:
        wall = time.perf_counter() - t0  # the trials' time, measured once: screen and report.md
        close()
        written.update(write_outputs(tune, study, out, wall, ran))

    try:
        search.optimize(tune, out, trials, workers=args.workers, scheduler=args.scheduler,
                        resume=args.resume, progress=show, report=report)  # fmt: skip
    except KeyboardInterrupt:
        close()
        print(f"interrupted: continue with gimbal-ws tune {args.tune} --resume --out {out}")
        raise
    finally:
        close()
    v = written["verdict"]
    start = v.start
    print(f"{written['n']} trials {written['wall']}; starting values: objective "
          f"{start.objective:.5g} ({'feasible' if start.feasible else 'infeasible'})")  # fmt: skip
    print(v.line())
    if v.params is not None:
        print("best.yaml: " + ", ".join(
            f"{k}={p:.5g}" if isinstance(p, float) else f"{k}={p}" for k, p in v.params.items()
        ))  # fmt: skip
    print(f"outputs: {out} (report.md{', best.yaml' if v.params is not None else ''}, trials.csv, plots)")
    return 0 if v.params is not None else 1
