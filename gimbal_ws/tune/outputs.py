"""What a tuning writes: best.yaml (a ROS 2 parameter file that ``--set`` takes back), trials.csv,
Optuna's plots (optimization history, parameter importances, parallel coordinates) and report.md
with the best trial's metrics and margins beside the starting values'."""

from __future__ import annotations

import math
import shlex
import warnings
from pathlib import Path
from typing import Any

from gimbal_common import yamltext
from gimbal_ws.rundata.paramfile import param_file_text
from gimbal_ws.tune.search import RESULT, SLOT, finished, start_result
from gimbal_ws.tune.spec import Tune
from gimbal_ws.tune.verdict import Verdict, verdict

PLOTS = {
    "history.png": "plot_optimization_history",
    "importances.png": "plot_param_importances",
    "parallel.png": "plot_parallel_coordinate",
}
REPORTED = (
    "rms_error",
    "max_abs_error",
    "overshoot_pct",
    "settling_time_s",
    "los_jitter_urad",
    "peak_voltage_V",
)


def trials_frame(tune: Tune, trials: list[Any]):
    """One row per finished trial: slot, Optuna number, state, feasible, objective, parameters,
    constraint values, margins, metrics (``<scenario>.`` first when there are several), error."""
    import pandas as pd

    rows = []
    for t in finished(trials):
        r = t.user_attrs[RESULT]
        row: dict[str, Any] = {"trial": t.user_attrs[SLOT], "number": t.number, "state": t.state.name,
                               "feasible": r["feasible"], "objective": r["objective"]}  # fmt: skip
        row.update(r["params"])
        row.update({f"constraint.{k}": v for k, v in r["violations"].items()})
        row.update({f"margin.{k}": v for k, v in r["margins"].items()})
        for name, metrics in r["metrics"].items():
            prefix = f"{name}." if len(tune.scenarios) > 1 else ""
            row.update({f"{prefix}{k}": v for k, v in metrics.items()})
        row["error"] = r["error"]
        rows.append(row)
    return pd.DataFrame(rows)


def best_yaml(tune: Tune, verdict: Verdict, out: Path) -> str:
    """best.yaml: what the tuning hands back (``verdict.params``), its header saying which trial or
    why the starting values, and commands that work from the directory the tuning ran in."""
    here = str(out / "best.yaml")  # as the user gave --out: it works from where they are
    fixed = [a for s in tune.fixed for a in ("--set", set_argument(s.key, s.value))]
    run = ["gimbal-ws", "run", shown_path(tune.scenarios[0].path), "--loop", tune.loop, *fixed, "--set", here]
    which = "the starting values" if verdict.keeps_start else f"trial {verdict.best.user_attrs[SLOT]}"
    header = [
        f"gimbal-ws tune {tune.path}, {tune.loop} loop: {verdict.line()}",
        f"{which}: {tune.direction} {_terms(tune)} = {verdict.objective:.6g}",
        *([] if verdict.keeps_start else [
            f"starting values: {', '.join(f'{k}={v!r}' for k, v in verdict.start.params.items())}"]),
        "from the directory the tuning ran in:",
        f"  a scenario: {shlex.join(run)}",
        f"  the nodes:  ros2 run gimbal_control controller_node --ros-args --params-file {shlex.quote(here)}",
    ]  # fmt: skip
    return param_file_text(verdict.params, "\n".join(header))


def shown_path(path: Path) -> str:
    """``path`` as a command typed in the current directory takes it: relative when below it (or
    already relative), else absolute."""
    if not path.is_absolute():
        return str(path)
    try:
        return str(path.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def set_argument(key: str, value: Any) -> str:
    """``KEY=VALUE`` as ``--set`` reads it back (VALUE a YAML flow scalar or collection)."""
    text = yamltext.dump(value, default_flow_style=True, width=1 << 30).strip()
    return f"{key}={text.removesuffix('...').strip()}"


def _terms(tune: Tune) -> str:
    return " + ".join(k if w == 1 else f"{w:g}*{k}" for k, w in tune.terms.items())


def plots(study: Any, out: Path) -> dict[str, str]:
    """Optuna's matplotlib plots; {file: "" when drawn, else why not}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import optuna
    import optuna.visualization.matplotlib as vis

    notes = {}
    for name, fn in PLOTS.items():
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                warnings.simplefilter("ignore", UserWarning)
                ax = getattr(vis, fn)(study)
            fig = ax.figure if hasattr(ax, "figure") else ax.flat[0].figure
            values = [t.value for t in study.get_trials(deepcopy=False) if t.value is not None]
            if name == "history.png" and values and min(values) > 0 and max(values) > 20 * min(values):
                ax.set_yscale("log")  # the first random trials' values can be far above the best
            fig.set_size_inches(9, 5.5)
            fig.tight_layout()
            fig.savefig(out / name, dpi=110)
            plt.close(fig)
            notes[name] = ""
        except (ValueError, RuntimeError, ZeroDivisionError, IndexError) as exc:
            notes[name] = f"not drawn: {exc}"
            plt.close("all")
    return notes


def _fmt(v: Any) -> str:
    if v is None:
        return "∞"
    if isinstance(v, float):
        return "—" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def report_md(tune: Tune, trials: list[Any], v: Verdict, notes: dict[str, str], wall: str) -> str:
    done = finished(trials)
    start, b = v.start, v.best
    n_feasible = sum(1 for t in done if t.user_attrs[RESULT]["feasible"])
    lines = [
        f"# Tuning {tune.name}",
        "",
        f"{len(done)} trials ({n_feasible} feasible), sampler {tune.sampler}, seed {tune.seed}, "
        f"{tune.loop} loop, {wall}. Objective: {tune.direction} {_terms(tune)}"
        + (" (weighted over the scenarios)" if len(tune.scenarios) > 1 else "")
        + ".",
        "",
        f"**Result:** {v.line()}.",
        "",
    ]
    if b is None:
        lines += ["**No feasible trial**: no parameters met every constraint. Widen the ranges, relax the",
                  "constraints or run more trials.", ""]  # fmt: skip
    br = v.best_result
    cols = ["starting values", *([f"best trial ({b.user_attrs[SLOT]})"] if br else [])]
    lines += ["| | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]

    def row(label: str, a: Any, c: Any = None) -> None:
        lines.append(f"| {label} | {_fmt(a)} |" + (f" {_fmt(c)} |" if br else ""))

    for key in tune.parameters:
        row(f"`{key}`", start.params[key], br["params"][key] if br else None)
    row("**objective**", start.objective, br["objective"] if br else None)
    row("feasible", "yes" if start.feasible else "no", "yes" if br else None)
    shown = list(dict.fromkeys([*tune.terms, *tune.spec, *(f"{c}.{m}" for c in ("elevation", "azimuth")
                                                          for m in REPORTED)]))  # fmt: skip
    for name in start.metrics:
        for key in shown:
            label = f"{name}: {key}" if len(tune.scenarios) > 1 else key
            row(label, start.metrics[name].get(key), br["metrics"].get(name, {}).get(key) if br else None)
    for key, value in start.margins.items():
        row(f"margin {key}", value, br["margins"].get(key) if br else None)
    lines.append("")
    lines.append(
        "Margins: the linear analysis of the loop at the control period (gimbal_ws.analysis.linear), "
        "worst over the scenarios; ∞: no crossover."
    )
    limits = [f"`{k}` {_limit(v)}" for k, v in {**tune.spec, **tune.margins}.items()]
    if limits:
        lines.append(f"Constraints: {', '.join(limits)} (every channel and loop for the margins).")
    if start.error:
        lines.append(f"Starting values: {start.error}")
    lines.append("")
    for name in PLOTS:
        lines.append(f"![{name}]({name})" if not notes.get(name) else f"{name}: {notes[name]}")
    lines += [
        "",
        "Files: "
        + ("best.yaml (`--set best.yaml`, or `--params-file best.yaml` for the nodes), " if v.params else "")
        + "trials.csv, tune.db (Optuna's storage: `--resume`).",
        "",
    ]
    return "\n".join(lines)


def _limit(lim: Any) -> str:
    parts = ([f">= {lim.min:g}"] if lim.min is not None else []) + (
        [f"<= {lim.max:g}"] if lim.max is not None else []
    )
    return " and ".join(parts)


def wall_text(seconds: float, ran: int, total: int) -> str:
    """How long the trials took, said alike on screen and in report.md."""
    return f"in {seconds:.1f} s" + (f" ({ran} of the trials run by this command)" if ran != total else "")


def write_outputs(tune: Tune, study: Any, out: Path, wall_s: float, ran: int) -> dict[str, Any]:
    """Every output file, ``wall_s`` the time of the ``ran`` trials this command ran; returns
    {verdict: Verdict, files: [...], n: trials finished, wall: the time as said (``wall_text``)}."""
    trials = study.get_trials(deepcopy=False)
    n = len(finished(trials))
    wall = wall_text(wall_s, ran, n)
    v = verdict(tune.direction, trials, start_result(tune, trials))
    files = [out / "trials.csv"]
    trials_frame(tune, trials).to_csv(files[0], index=False)
    best_path = out / "best.yaml"
    if v.params is not None:
        best_path.write_text(best_yaml(tune, v, out), encoding="utf-8")
        files.append(best_path)
    elif best_path.exists():
        best_path.unlink()
    notes = plots(study, out)
    files += [out / n for n, why in notes.items() if not why]
    (out / "report.md").write_text(report_md(tune, trials, v, notes, wall), encoding="utf-8")
    files.append(out / "report.md")
    return {"verdict": v, "files": files, "n": n, "wall": wall}
