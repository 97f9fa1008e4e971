"""A study's summary.json (statistics per loop and metric, yield against ``spec:``) and report.md
with figures: histograms, metric against each varied parameter, sensitivity (Spearman rank
correlation), yield."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from gimbal_ws.study.execute import metric_columns
from gimbal_ws.study.spec import Study

STATS = ("mean", "std", "min", "p5", "p50", "p95", "max")
UNITS = {
    "overshoot_pct": "%",
    "rise_time_s": "s",
    "settling_time_s": "s",
    "steady_state_error": "deg/s or deg",
    "rms_error": "deg/s or deg",
    "max_abs_error": "deg/s or deg",
    "los_jitter_urad": "µrad",
    "peak_voltage_V": "V",
    "peak_current_A": "A",
}


def _stats(x: np.ndarray) -> dict[str, Any]:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"n": 0, **{s: None for s in STATS}}
    p5, p50, p95 = np.percentile(x, [5, 50, 95])
    return {
        "n": int(x.size),
        "mean": float(np.mean(x)),
        "std": float(np.std(x, ddof=1)) if x.size > 1 else 0.0,
        "min": float(np.min(x)),
        "p5": float(p5),
        "p50": float(p50),
        "p95": float(p95),
        "max": float(np.max(x)),
    }


def passes(frame, study: Study) -> dict[str, np.ndarray]:
    """Per spec limit: boolean array over the frame's rows (a NaN metric or a failed run fails)."""
    out = {}
    ok = (frame["status"] == "ok").to_numpy()
    for key, lim in study.spec.items():
        v = frame[key].to_numpy(dtype=float)
        good = ok & np.isfinite(v)
        if lim.min is not None:
            good &= v >= lim.min
        if lim.max is not None:
            good &= v <= lim.max
        out[key] = good
    return out


def _spearman(x: np.ndarray, y: np.ndarray) -> float:
    from scipy.stats import spearmanr

    sel = np.isfinite(x) & np.isfinite(y)
    if sel.sum() < 3 or np.ptp(x[sel]) == 0 or np.ptp(y[sel]) == 0:
        return math.nan
    return float(spearmanr(x[sel], y[sel]).statistic)


def numeric_keys(frame, study: Study) -> list[str]:
    return [k for k in study.keys if np.issubdtype(frame[k].dtype, np.number)]


def summarize(frame, study: Study) -> dict[str, Any]:
    loops: dict[str, Any] = {}
    for loop in study.loops:
        sub = frame[frame["loop"] == loop]
        ok = sub[sub["status"] == "ok"]
        metrics = {c: _stats(ok[c].to_numpy(dtype=float)) for c in metric_columns() if ok[c].notna().any()}
        entry: dict[str, Any] = {
            "runs": int(len(sub)),
            "ok": int(len(ok)),
            "invalid": int((sub["status"] == "invalid").sum()),
            "failed": int((sub["status"] == "failed").sum()),
            "metrics": metrics,
        }
        if study.spec:
            p = passes(sub, study)
            every = np.logical_and.reduce(list(p.values())) if p else np.ones(len(sub), bool)
            entry["yield"] = {
                "all": float(every.mean()) if len(sub) else None,
                "passed": int(every.sum()),
                "limits": {k: float(v.mean()) if len(sub) else None for k, v in p.items()},
            }
        sens = {}
        for key in numeric_keys(frame, study):
            sens[key] = {
                c: _spearman(ok[key].to_numpy(dtype=float), ok[c].to_numpy(dtype=float)) for c in metrics
            }
        entry["sensitivity_spearman"] = sens
        loops[loop] = entry
    return {
        "study": study.name,
        "scenario": str(study.scenario_path),
        "seed": study.seed,
        "runs": study.n_runs,
        "design": "monte_carlo" if study.vary else "grid",
        "varied": study.keys,
        "spec": {k: {"min": v.min, "max": v.max} for k, v in study.spec.items()},
        "loops": loops,
    }


def _clean(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_clean(v) for v in obj]
    return obj


def write_summary(summary: dict[str, Any], path: Path) -> None:
    path.write_text(json.dumps(_clean(summary), indent=2, allow_nan=False) + "\n", encoding="utf-8")


def _figure_metrics(frame, study: Study) -> list[str]:
    """The metric columns worth plotting: the spec'd ones, else the main ones with data (a figure
    of every metric against every parameter costs more than the runs of a small study)."""
    main = ("overshoot_pct", "settling_time_s", "rms_error", "los_jitter_urad")
    cols = list(study.spec)
    if cols:
        return cols
    for c in metric_columns():
        if c.split(".", 1)[1] in main and c not in cols and frame[c].notna().any():
            cols.append(c)
    return cols


def figures(frame, study: Study, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    cols = _figure_metrics(frame, study)
    ok = frame[frame["status"] == "ok"]
    colors = {"traditional": "tab:orange", "cascade": "tab:blue"}
    if cols:
        n = len(cols)
        ncol = min(4, n)
        nrow = math.ceil(n / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(4 * ncol, 3 * nrow), squeeze=False)
        for ax, c in zip(axes.flat, cols, strict=False):
            for loop in study.loops:
                v = ok[ok["loop"] == loop][c].to_numpy(dtype=float)
                v = v[np.isfinite(v)]
                if v.size:
                    ax.hist(v, bins=30, alpha=0.6, label=loop, color=colors.get(loop))
            lim = study.spec.get(c)
            for bound in (lim.min, lim.max) if lim else ():
                if bound is not None:
                    ax.axvline(bound, color="k", ls="--", lw=1)
            ax.set_title(f"{c} [{UNITS[c.split('.', 1)[1]]}]", fontsize=9)
            ax.legend(fontsize=7)
        for ax in list(axes.flat)[n:]:
            ax.set_visible(False)
        fig.suptitle(f"{study.name}: distributions ({len(ok)} ok rows)")
        fig.tight_layout()
        p = out / "histograms.png"
        fig.savefig(p, dpi=90)
        plt.close(fig)
        paths.append(p)
    keys = numeric_keys(frame, study)
    if cols and keys:
        # a column per parameter, a row per metric, sharing their axes: tick labels on the outer
        # axes only and a fixed layout (tight_layout's text measuring of every tick label of a
        # 6 x 7 grid cost more CPU than the runs of a 100-run study)
        fig, axes = plt.subplots(
            len(cols), len(keys), figsize=(3.2 * len(keys), 2.6 * len(cols)), squeeze=False,
            sharex="col", sharey="row",
        )  # fmt: skip
        for i, c in enumerate(cols):
            for j, key in enumerate(keys):
                ax = axes[i, j]
                for loop in study.loops:
                    sub = ok[ok["loop"] == loop]
                    ax.plot(sub[key], sub[c], ".", ms=2, alpha=0.5, color=colors.get(loop), label=loop)
                if i == len(cols) - 1:
                    ax.set_xlabel(f"{key} (SI)", fontsize=8)
                if j == 0:
                    ax.set_ylabel(c, fontsize=8)
                ax.tick_params(labelsize=7)
                ax.locator_params(axis="x", nbins=4)
        axes[0, 0].legend(fontsize=7)
        fig.suptitle(f"{study.name}: metrics against the varied parameters")
        fig.subplots_adjust(left=0.9 / (3.2 * len(keys)), right=0.99, bottom=0.55 / (2.6 * len(cols)),
                            top=1.0 - 0.45 / (2.6 * len(cols)), wspace=0.08, hspace=0.1)  # fmt: skip
        p = out / "metric_vs_parameter.png"
        fig.savefig(p, dpi=80)
        plt.close(fig)
        paths.append(p)
    return paths


def _f(v: Any, spec: str = ".4g") -> str:
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def markdown(summary: dict[str, Any], study: Study, figs: list[Path], wall_s: float | None) -> str:
    lines = [f"# Study {study.name}", ""]
    if study.path:
        design = summary["design"].replace("_", " ")
        lines += [
            f"Study file `{study.path}`, base scenario `{study.scenario_path.name}`, seed {study.seed}, "
            f"{study.n_runs} runs ({design}) x {len(study.loops)} loop(s)."
        ]
    if wall_s is not None:
        lines += [
            "",
            f"Wall time {wall_s:.1f} s ({study.n_runs * len(study.loops) / wall_s:.1f} run-loops/s).",
        ]
    lines += ["", "Varied: " + (", ".join(f"`{k}`" for k in study.keys) or "nothing"), ""]
    for loop, e in summary["loops"].items():
        lines += [
            f"## {loop}",
            "",
            f"{e['ok']} ok, {e['invalid']} invalid, {e['failed']} failed of {e['runs']}.",
            "",
        ]
        if "yield" in e:
            y = e["yield"]
            lines += [
                f"**Yield: {_f(100 * y['all'], '.1f')} %** ({y['passed']} of {e['runs']} meet every limit)",
                "",
                "| limit | pass % |",
                "|---|---|",
            ]
            for k, frac in y["limits"].items():
                lim = study.spec[k]
                rng = " ≤ ".join(x for x in (_f(lim.min), k, _f(lim.max)) if x != "—")
                lines.append(f"| {rng} | {_f(100 * frac, '.1f')} |")
            lines.append("")
        lines += [
            "| metric | n | mean | std | min | p5 | p50 | p95 | max |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for c, s in e["metrics"].items():
            lines.append(f"| {c} | {s['n']} | " + " | ".join(_f(s[k]) for k in STATS) + " |")
        lines.append("")
        sens = e["sensitivity_spearman"]
        if sens:
            ranked = sorted(
                ((abs(r), key, c, r) for key, d in sens.items() for c, r in d.items() if math.isfinite(r)),
                reverse=True,
            )
            lines += [
                "Sensitivity (Spearman rank correlation of each metric with each varied value; the "
                "largest |ρ| first):",
                "",
                "| rank | parameter | metric | ρ |",
                "|---|---|---|---|",
            ]
            for i, (_, key, c, r) in enumerate(ranked[:15], 1):
                lines.append(f"| {i} | {key} | {c} | {r:+.3f} |")
            lines.append("")
    for p in figs:
        lines += [f"![{p.stem}]({p.name})", ""]
    return "\n".join(lines)
