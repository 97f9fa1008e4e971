"""A study's summary.json (statistics per loop and metric, yield against ``spec:``) and report.md
with figures: histograms, metric against each varied parameter, sensitivity (Spearman rank
correlation), yield."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from gimbal_ws.analysis.metrics import METRIC_UNITS
from gimbal_ws.study.execute import Offload, here, metric_columns
from gimbal_ws.study.spec import Study

STATS = ("mean", "std", "min", "p5", "p50", "p95", "max")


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


def average_ranks(a: np.ndarray) -> np.ndarray:
    """Ranks 1..n of ``a``, tied values sharing the average of their ranks (as
    scipy.stats.rankdata's default, without importing scipy.stats: seconds of a study's report)."""
    order = np.argsort(a, kind="mergesort")
    s = a[order]
    first = np.empty(a.size, dtype=bool)
    first[:1] = True
    first[1:] = s[1:] != s[:-1]
    starts = np.flatnonzero(first)
    ends = np.append(starts[1:], a.size)  # a tie group holds the sorted positions starts..ends-1
    ranks = np.empty(a.size)
    ranks[order] = ((starts + ends + 1) / 2.0)[np.cumsum(first) - 1]
    return ranks


def spearman(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's rank correlation of the finite pairs of x and y (the Pearson correlation of their
    average ranks, as scipy.stats.spearmanr's statistic); NaN for fewer than 3 pairs or a constant."""
    sel = np.isfinite(x) & np.isfinite(y)
    if sel.sum() < 3 or np.ptp(x[sel]) == 0 or np.ptp(y[sel]) == 0:
        return math.nan
    rx, ry = average_ranks(x[sel]), average_ranks(y[sel])
    rx -= rx.mean()
    ry -= ry.mean()
    r = float(np.dot(rx, ry) / math.sqrt(float(np.dot(rx, rx)) * float(np.dot(ry, ry))))
    return max(-1.0, min(1.0, r))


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
                c: spearman(ok[key].to_numpy(dtype=float), ok[c].to_numpy(dtype=float)) for c in metrics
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


COLORS = {"traditional": "tab:orange", "cascade": "tab:blue"}


def warm_figures() -> None:
    """Import what the figures are drawn with (matplotlib's Figure and Agg: 0.5 s of CPU) and draw
    a little text (its first draw loads the font: a quarter of a second more), e.g. in the worker
    that will draw them while a study's runs go on."""
    import io

    from matplotlib.figure import Figure

    fig = Figure(figsize=(1, 1))
    fig.add_axes((0, 0, 1, 1)).text(0.5, 0.5, "0.1", fontsize=7)
    fig.savefig(io.BytesIO(), dpi=10, format="png")


def figures(frame, study: Study, out: Path, offload: Offload = here) -> Callable[[], list[Path]]:
    """histograms.png (one panel per metric) and metric_vs_parameter.png (a scatter matrix),
    drawn with matplotlib's Figure and Agg directly (no pyplot) and cheaply: the figures of a
    study cost more than its runs when each of 40 panels was an Axes with its own ticks.

    Both are started at once by ``offload`` (in a worker process); the returned function writes
    them and returns their paths: what the caller does in between runs beside the drawing."""
    cols = _figure_metrics(frame, study)
    keys = numeric_keys(frame, study)
    drawn = offload(figure_pngs, ok_values(frame, study, [*cols, *keys]), study, cols, keys) if cols else None

    def finish() -> list[Path]:
        if drawn is None:
            return []
        paths = []
        for name, png in zip(("histograms.png", "metric_vs_parameter.png"), drawn(), strict=True):
            if png is not None:
                (out / name).write_bytes(png)
                paths.append(out / name)
        return paths

    return finish


OkValues = dict[str, dict[str, np.ndarray]]  # loop -> column -> its values in the loop's ok rows


def ok_values(frame, study: Study, names: list[str]) -> OkValues:
    """The figures' data: each loop's ok rows' values of ``names`` (float arrays), what is sent to
    the process that draws them (plain arrays: it need not import pandas to read them)."""
    ok = (frame["status"] == "ok").to_numpy()
    loops = frame["loop"].to_numpy()
    values = {c: frame[c].to_numpy(dtype=float) for c in dict.fromkeys(names)}
    return {lp: {c: v[ok & (loops == lp)] for c, v in values.items()} for lp in study.loops}


def figure_pngs(ok: OkValues, study: Study, cols: list[str], keys: list[str]) -> tuple[bytes, bytes | None]:
    """The PNG files' bytes of the histograms and of the scatter matrix (None without numeric
    varied values)."""
    return histograms_png(ok, study, cols), scatter_matrix_png(ok, study, cols, keys) if keys else None


def histograms_png(ok: OkValues, study: Study, cols: list[str]) -> bytes:
    import io

    from matplotlib.figure import Figure

    n = len(cols)
    ncol = min(4, n)
    nrow = math.ceil(n / ncol)
    fig = Figure(figsize=(4 * ncol, 3 * nrow))
    axes = fig.subplots(nrow, ncol, squeeze=False)
    for ax, c in zip(axes.flat, cols, strict=False):
        data = {}
        for loop in study.loops:
            v = ok[loop][c]
            data[loop] = v[np.isfinite(v)]
        for loop, v in data.items():
            if v.size:  # a filled step outline: one artist where ax.hist draws a patch per bin
                counts, edges = np.histogram(v, bins=30)
                ax.stairs(counts, edges, fill=True, alpha=0.6, label=loop, color=COLORS.get(loop))
        lim = study.spec.get(c)
        for bound in (lim.min, lim.max) if lim else ():
            if bound is not None:
                ax.axvline(bound, color="k", ls="--", lw=1)
        ax.set_title(f"{c} [{METRIC_UNITS[c.split('.', 1)[1]]}]", fontsize=9)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.suptitle(f"{study.name}: distributions ({sum(len(v[cols[0]]) for v in ok.values())} ok rows)")
    # a fixed layout (tight_layout measures every tick label's text)
    fig.subplots_adjust(left=0.5 / (4 * ncol), right=0.99, bottom=0.35 / (3 * nrow),
                        top=1.0 - 0.6 / (3 * nrow), wspace=0.2, hspace=0.35)  # fmt: skip
    png = io.BytesIO()
    fig.savefig(png, dpi=90, format="png")
    return png.getvalue()


def _span(v: np.ndarray) -> tuple[float, float]:
    v = v[np.isfinite(v)]
    if v.size == 0:
        return 0.0, 1.0
    lo, hi = float(v.min()), float(v.max())
    return (lo - 0.5, hi + 0.5) if hi == lo else (lo, hi)


def scatter_matrix_png(ok: OkValues, study: Study, cols: list[str], keys: list[str]) -> bytes:
    """Each metric (a row) against each varied parameter (a column), every cell scaled to the range
    of its parameter and metric over all ok rows (printed at the cell edges), drawn in one Axes:
    a line of points per loop and one outline of the cells; the PNG file's bytes."""
    import io

    from matplotlib.figure import Figure

    nr, nc, pad = len(cols), len(keys), 0.05
    xspan = {k: _span(np.concatenate([v[k] for v in ok.values()])) for k in keys}
    yspan = {c: _span(np.concatenate([v[c] for v in ok.values()])) for c in cols}
    fig = Figure(figsize=(1.9 * nc + 1.8, 1.5 * nr + 1.1))
    ax = fig.add_axes((1.6 / (1.9 * nc + 1.8), 0.6 / (1.5 * nr + 1.1), 1.9 * nc / (1.9 * nc + 1.8),
                       1.5 * nr / (1.5 * nr + 1.1)))  # fmt: skip
    ax.set_axis_off()
    ax.set_xlim(-0.01, nc + 0.01)
    ax.set_ylim(-0.01, nr + 0.01)
    for loop in study.loops:
        sub = ok[loop]
        xs, ys = [], []
        for i, c in enumerate(cols):
            y = sub[c]
            ylo, yhi = yspan[c]
            for j, k in enumerate(keys):
                xlo, xhi = xspan[k]
                xs.append(j + pad + (1 - 2 * pad) * (sub[k] - xlo) / (xhi - xlo))
                ys.append(nr - 1 - i + pad + (1 - 2 * pad) * (y - ylo) / (yhi - ylo))
        if xs:
            ax.plot(np.concatenate(xs), np.concatenate(ys), ".", ms=2, alpha=0.5, color=COLORS.get(loop),
                    label=loop)  # fmt: skip
    frame_x, frame_y = [], []
    for i in range(nr):
        for j in range(nc):
            frame_x += [j + 0.02, j + 0.98, j + 0.98, j + 0.02, j + 0.02, math.nan]
            frame_y += [i + 0.02, i + 0.02, i + 0.98, i + 0.98, i + 0.02, math.nan]
    ax.plot(frame_x, frame_y, "-", color="0.6", lw=0.6)
    for j, k in enumerate(keys):
        lo, hi = xspan[k]
        label = k if len(k) <= 26 else "{}\n.{}".format(*k.rsplit(".", 1))  # a long key on two lines
        ax.text(j + 0.5, -0.08, label, ha="center", va="top", fontsize=7)
        ax.text(j + 0.03, 0.0, f"{lo:.3g}", ha="left", va="top", fontsize=6, color="0.3")
        ax.text(j + 0.97, 0.0, f"{hi:.3g}", ha="right", va="top", fontsize=6, color="0.3")
    for i, c in enumerate(cols):
        lo, hi = yspan[c]
        row = nr - 1 - i
        ax.text(
            -0.06,
            row + 0.5,
            f"{c}\n[{METRIC_UNITS[c.split('.', 1)[1]]}]",
            ha="right",
            va="center",
            fontsize=7,
        )
        ax.text(0.0, row + 0.04, f"{lo:.3g}", ha="right", va="bottom", fontsize=6, color="0.3")
        ax.text(0.0, row + 0.96, f"{hi:.3g}", ha="right", va="top", fontsize=6, color="0.3")
    ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=len(study.loops), markerscale=4)
    fig.suptitle(f"{study.name}: metrics (rows) against the varied parameters (columns, SI), each cell"
                 " spanning the ranges printed at its edges", fontsize=9)  # fmt: skip
    png = io.BytesIO()
    fig.savefig(png, dpi=80, format="png")
    return png.getvalue()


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
