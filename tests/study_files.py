"""The small Monte Carlo studies the study tests run: test2_a2 cut to 0.2 s, the unbalance's CG
offset drawn (the study's main uncertainty) plus a few more parameters. Shared by test_study.py and
test_study_dask.py (import it as run_procs is imported)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CG_OFFSET = "plant.inner.cg_offset: {normal: {mean: 0.76 mm, std: 0.15 mm}, min: 0 mm}"


def small_study(
    name: str, *, seed: int, samples: int, vary: Sequence[str], settings: Sequence[str] = (), tail: str = ""
) -> str:
    """A study file's text: line 1 version, 2 name, 3 scenario, 4 seed, 5 samples, then
    ``settings`` (one line each), ``set:`` the 0.2 s duration (2 lines), ``vary:`` with the CG
    offset and ``vary`` (one line each), then ``tail``."""
    lines = [
        "version: 1",
        f"name: {name}",
        f"scenario: {REPO}/scenarios/test2_a2.yaml",
        f"seed: {seed}",
        f"samples: {samples}",
        *settings,
        "set:",
        "  duration: 0.2 s",
        "vary:",
        f"  {CG_OFFSET}",
        *(f"  {v}" for v in vary),
    ]
    return "\n".join(lines) + "\n" + tail


def write_study(directory: Path, text: str) -> Path:
    """``text`` as ``directory``/<its name>.yaml."""
    name = next(ln.split(":", 1)[1].strip() for ln in text.splitlines() if ln.startswith("name:"))
    path = directory / f"{name}.yaml"
    path.write_text(text)
    return path
