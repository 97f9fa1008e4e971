"""The paper's result figures (Figs 8-11, 13, 14) from recorded runs, as PNG.

Each figure has two panels, traditional loop (Fig 2) | cascade loop (Fig 6), with the runs of one test
overlaid (S1-S4 or a1-a4), the command dashed. The panels do not share a y axis: the traditional
loop's responses under acceleration are tens of times larger than the cascade's, and one shared scale
would flatten the cascade curves. A run that is missing or failed is named in its panel.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from gimbal_ws.schema import RunMeta, column
from gimbal_ws.traces import RunTraces  # noqa: E402

DEG = 180.0 / np.pi
LOOPS = ("traditional", "cascade")
LOOP_TITLES = {"traditional": "traditional loop (Fig 2)", "cascade": "cascade loop (Fig 6)"}
# channel -> (column in LOS arrays [el, az], column in los_rate [r, e, d], symbol)
_RATE_SYMBOL = {"elevation": "ω_Ae", "azimuth": "ω_Ad"}
_ANGLE_SYMBOL = {"elevation": "ε_LOS", "azimuth": "η_LOS"}


@dataclass(frozen=True)
class FigureSpec:
    """One of the paper's figures: which runs, which channel, which quantity."""

    number: str  # "8", "9", ...
    channel: str  # elevation | azimuth
    kind: str  # rate | angle
    scenarios: tuple[str, ...]
    labels: tuple[str, ...]  # legend label per scenario
    title: str  # the paper's caption

    @property
    def filename(self) -> str:
        return f"fig{self.number}_{self.channel}_{'tracking' if self.kind == 'angle' else 'rate'}.png"


_S = tuple(f"test1_S{i}" for i in range(1, 5))
_S_LABELS = ("S1: base 0 deg/s", "S2: base 5 deg/s", "S3: base 10 deg/s", "S4: base 15 deg/s")
_A = tuple(f"test2_a{i}" for i in range(1, 5))
_T = tuple(f"tracking_a{i}" for i in range(1, 5))
_A_LABELS = ("a1: 100 g", "a2: 200 g", "a3: 300 g", "a4: 400 g")

PAPER_FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec("8", "elevation", "rate", _S, _S_LABELS, "The elevation loop response for different rates"),
    FigureSpec("9", "azimuth", "rate", _S, _S_LABELS, "The azimuth loop response for different rates"),
    FigureSpec(
        "10", "elevation", "rate", _A, _A_LABELS, "The elevation loop response for different accelerations"
    ),
    FigureSpec(
        "11", "azimuth", "rate", _A, _A_LABELS, "The azimuth loop response for different accelerations"
    ),
    FigureSpec(
        "13",
        "elevation",
        "angle",
        _T,
        _A_LABELS,
        "The elevation tracking loop response for different accelerations",
    ),  # fmt: skip
    FigureSpec(
        "14",
        "azimuth",
        "angle",
        _T,
        _A_LABELS,
        "The azimuth tracking loop response for different accelerations",
    ),  # fmt: skip
)

_TEST = {"8": "Test 1, Table 3", "9": "Test 1, Table 3", "10": "Test 2, Table 4", "11": "Test 2, Table 4"}
_TEST.update({"13": "tracking, Test 2, T = 0.08 s", "14": "tracking, Test 2, T = 0.08 s"})


def caption(spec: FigureSpec) -> str:
    """What the figure shows, for the report."""
    what = (
        f"inertial LOS rate {_RATE_SYMBOL[spec.channel]} (deg/s) against the rate command"
        if spec.kind == "rate"
        else f"LOS angle {_ANGLE_SYMBOL[spec.channel]} (deg) against the angle command"
    )
    return (
        f"Fig {spec.number} ({_TEST[spec.number]}): {what}; left panel traditional loop, right panel "
        f"cascade loop, {', '.join(s.split(':')[0] for s in spec.labels)} overlaid (solid), "
        "command dashed; each panel has its own y scale."
    )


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
        f"LOS rate {_RATE_SYMBOL[spec.channel]} ({unit})"
        if spec.kind == "rate"
        else f"LOS angle {_ANGLE_SYMBOL[spec.channel]} ({unit})"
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
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=9, loc="best")
    fig.suptitle(f"Fig. {spec.number}. {spec.title}.{(' ' + note) if note else ''}", fontsize=12)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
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
