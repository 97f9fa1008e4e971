"""The paper's result figures (Figs 8-11, 13, 14) from recorded runs, as PNG (which figures:
gimbal_ws.report.figure_specs).

Each figure has two panels, traditional loop (Fig 2) | cascade loop (Fig 6), with the runs of one test
overlaid (S1-S4 or a1-a4), the command dashed. The panels do not share a y axis: the traditional
loop's responses under acceleration are tens of times larger than the cascade's, and one shared scale
would flatten the cascade curves. A run that is missing or failed is named in its panel.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from gimbal_common.names import LOOPS  # noqa: E402

from gimbal_ws.report.figure_specs import ANGLE_SYMBOL, PAPER_FIGURES, RATE_SYMBOL, FigureSpec  # noqa: E402
from gimbal_ws.rundata.layout import RunMeta, column  # noqa: E402
from gimbal_ws.rundata.traces import RunTraces  # noqa: E402

__all__ = ["PAPER_FIGURES", "FigureSpec", "paper_figures", "plot_figure"]

DEG = 180.0 / np.pi
PNG_COMPRESS_LEVEL = 1
LOOP_TITLES = {"traditional": "traditional loop (Fig 2)", "cascade": "cascade loop (Fig 6)"}


def _signals(tr: RunTraces, spec: FigureSpec) -> tuple[np.ndarray, np.ndarray]:
    meta = RunMeta(kind=spec.kind)
    response, command, _unit = meta.judged
    y = getattr(tr, response)[:, column(response, spec.channel)]
    r = getattr(tr, command)[:, column(command, spec.channel)]
    return y * DEG, r * DEG


def plot_figure(
    spec: FigureSpec,
    runs: Mapping[tuple[str, str], RunTraces],
    out: Path,
    failed: Mapping[tuple[str, str], str] | None = None,
    note: str = "",
) -> Path:
    """Write ``spec`` from ``runs`` ((scenario, loop) -> traces) to ``out``; ``failed``: failed runs."""
    failed = failed or {}
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6), squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    unit = "deg/s" if spec.kind == "rate" else "deg"
    ylabel = (
        f"LOS rate {RATE_SYMBOL[spec.channel]} ({unit})"
        if spec.kind == "rate"
        else f"LOS angle {ANGLE_SYMBOL[spec.channel]} ({unit})"
    )
    for col, loop in enumerate(LOOPS):
        ax = axes[0][col]
        missing = []
        cmd_drawn = False
        for i, (scenario, label) in enumerate(zip(spec.scenarios, spec.labels, strict=True)):
            tr = runs.get((scenario, loop))
            if tr is None:
                why = "failed" if (scenario, loop) in failed else "not run"
                missing.append(f"{label.split(':')[0]} {why}")
                continue
            y, r = _signals(tr, spec)
            ax.plot(tr.t, y, color=colors[i % len(colors)], lw=1.4, label=label)
            if not cmd_drawn:
                ax.plot(tr.t, r, color="black", lw=1.1, ls="--", label="command")
                cmd_drawn = True
        if missing:
            ax.text(
                0.98, 0.04, "\n".join(missing), transform=ax.transAxes, ha="right", va="bottom",
                color="crimson", fontsize=10, fontweight="bold",
            )  # fmt: skip
        ax.set_title(LOOP_TITLES[loop], fontsize=11)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        handles, labels = ax.get_legend_handles_labels()
        if handles:  # the responses in the paper's order, then the command
            order = sorted(range(len(labels)), key=lambda i: labels[i] == "command")
            ax.legend([handles[i] for i in order], [labels[i] for i in order], fontsize=9, loc="best")
    fig.suptitle(f"Fig. {spec.number}. {spec.title}.{(' ' + note) if note else ''}", fontsize=12)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    # zlib level 1, not 6 (PIL's): the same pixels, a file ~7 % larger, a quarter less CPU a figure
    fig.savefig(out, dpi=110, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
    plt.close(fig)
    return out


def paper_figures(
    runs: Mapping[tuple[str, str], RunTraces],
    out_dir: Path,
    failed: Mapping[tuple[str, str], str] | None = None,
    note: str = "",
) -> list[tuple[FigureSpec, Path]]:
    """Every paper figure with at least one of its runs present or failed; (spec, path) pairs."""
    failed = failed or {}
    written = []
    for spec in PAPER_FIGURES:
        keys = {(s, lp) for s in spec.scenarios for lp in LOOPS}
        if keys & (set(runs) | set(failed)):
            written.append((spec, plot_figure(spec, runs, Path(out_dir) / spec.filename, failed, note)))
    return written
