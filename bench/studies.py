"""studies: the Monte Carlo of studies/test2_a2_tolerances.yaml (``gimbal-ws study``: process start,
workers, runs, results, summary, report and figures) at its 1000 runs with one worker (in-process)
and two (a local Dask cluster), and ``gimbal-ws freqresp`` of four frequencies; study-scale: the same
study at 10,000 runs on two workers, with the resident memory of its whole process tree, and a
sample of its runs done again one at a time (``gimbal-ws study --only INDEX``), which must give the
same rows, value for value, and on one worker. Both report two workers' speed-up over one."""

from __future__ import annotations

import csv
import json
import math
import random
import re
import subprocess
from pathlib import Path

from .commands import scenario
from .harness import BenchError, Case, Group, Sample, Tree


def _study_files(samples: int, files: dict[str, Path]):
    """A ``prepare`` writing each tree's own copy of the study with ``samples`` runs on that tree's
    scenario into ``files[label]``."""

    def prepare(tree: Tree, scratch: Path) -> None:
        text = (tree.root / "studies" / "test2_a2_tolerances.yaml").read_text()
        text, n = re.subn(r"(?m)^samples: \d+", f"samples: {samples}", text)
        text, m = re.subn(r"(?m)^scenario: .*$", f"scenario: {scenario(tree, 'test2_a2')}", text)
        if n != 1 or m != 1:
            raise BenchError(f"studies ({tree.label}): test2_a2_tolerances.yaml has no samples/scenario line")
        files[tree.label] = scratch / "study.yaml"
        files[tree.label].write_text(text)

    return prepare


def _study(files: dict[str, Path], workers: int):
    return lambda t, d: [
        str(t.cli),
        "study",
        str(files[t.label]),
        "--workers",
        str(workers),
        "--out",
        str(d / "study"),
        "--no-progress",
    ]


def _rows_alone(files: dict[str, Path], sample: int):
    """A ``check``: ``sample`` runs of the study's results (its first, its last and others drawn
    with a fixed seed), each done again alone by ``gimbal-ws study --only INDEX`` in a process of
    its own, equal their rows of ``results.csv`` exactly (every column; NaN where NaN)."""

    def check(tree: Tree, scratch: Path) -> str:
        with (scratch / "study" / "results.csv").open(newline="") as f:
            table = {(int(r["run"]), r["loop"]): r for r in csv.DictReader(f)}
        n = 1 + max(run for run, _ in table)
        picks = sorted({0, n - 1, *random.Random(n).sample(range(n), min(n, max(0, sample - 2)))})
        for i in picks:
            argv = [
                str(tree.cli),
                "study",
                str(files[tree.label]),
                "--only",
                str(i),
                "--out",
                str(scratch / "alone"),
            ]
            proc = subprocess.run(
                argv, env=tree.env(), cwd=tree.root, capture_output=True, text=True, timeout=300
            )
            rows = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
            if proc.returncode not in (0, 1) or not rows:
                raise BenchError(f"study --only {i} exited {proc.returncode}: {proc.stderr[-1500:]}")
            for row in rows:
                want = table[(int(row["run"]), row["loop"])]
                bad = [k for k, v in row.items() if not _same(want.get(k), v)]
                if bad or set(row) != set(want):
                    raise BenchError(
                        f"run {i} ({row['loop']}) alone differs from its row in {bad or 'its columns'}"
                    )
        return f"{len(picks)} of {n} runs done alone equal their rows"

    return check


def _same(written: str | None, alone) -> bool:
    """Whether a results.csv cell equals the value ``--only`` printed (JSON: null for NaN)."""
    if written is None:
        return False
    if alone is None:
        return written == "" or math.isnan(float(written))
    if isinstance(alone, str):
        return written == alone
    return float(written) == float(alone)


def _scaling(one: str, two: str):
    """A group's ``derived``: two workers' speed-up over one on the same study, the round's own
    (``two_over_one``: one worker's wall time over two workers')."""

    def derived(got: dict[str, Sample]) -> dict[str, dict[str, float]]:
        return {two: {"two_over_one": got[one].wall_s / got[two].wall_s}}

    return derived


def groups(quick: bool) -> list[Group]:
    samples = 4 if quick else 1000
    freqs = "1" if quick else "0.5,1,2,5"
    files: dict[str, Path] = {}
    what = f"{samples}-run Monte Carlo, both loops"
    return [
        Group(
            [
                Case("study 1 worker", f"{what}, 1 worker", _study(files, 1), tree_rss=True),
                Case("study 2 workers", f"{what}, 2 workers", _study(files, 2), tree_rss=True),
                Case(
                    "freqresp",
                    f"freqresp test2_a2 base.j -> elevation at {freqs} Hz",
                    lambda t, d: [
                        str(t.cli),
                        "freqresp",
                        scenario(t, "test2_a2"),
                        "--input",
                        "base.j",
                        "--output",
                        "elevation",
                        "--freqs",
                        freqs,
                        "--out",
                        str(d / "fr"),
                    ],
                ),
            ],
            prepare=_study_files(samples, files),
            derived=_scaling("study 1 worker", "study 2 workers"),
        )
    ]


def scale_groups(quick: bool) -> list[Group]:
    samples = 40 if quick else 10_000
    files: dict[str, Path] = {}
    one, two = "study 10k 1 worker", "study 10k 2 workers"
    cases = [
        Case(
            two,
            f"{samples}-run Monte Carlo, both loops, 2 workers (tree RSS: client and workers)",
            _study(files, 2),
            timeout_s=1800.0,
            tree_rss=True,
            check=_rows_alone(files, 4 if quick else 12),
        ),
        Case(one, f"{samples}-run Monte Carlo, both loops, 1 worker", _study(files, 1), timeout_s=1800.0),
    ]
    return [Group(cases, prepare=_study_files(samples, files), derived=_scaling(one, two))]
