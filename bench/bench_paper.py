"""--paper: `gimbal-ws paper` end to end, into a temporary directory."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from harness import load


def run(a) -> dict[str, Any]:
    tmp = Path(tempfile.mkdtemp(prefix="bench_paper_"))
    la = load()
    t0 = time.perf_counter()
    proc = subprocess.run(
        [
            str(Path(sys.executable).parent / "gimbal-ws"),
            "paper",
            "--out",
            str(tmp / "paper"),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t0
    report = tmp / "paper" / "report.md"
    failed = []
    if proc.returncode != 0 and report.exists():  # keep why runs failed before the output goes
        failed = [line for line in report.read_text().splitlines() if "fail" in line.lower()][:20]
    shutil.rmtree(tmp, ignore_errors=True)
    return {
        "wall_s": wall,
        "exit_code": proc.returncode,
        "loadavg": la,
        "loadavg_at_end": load(),
        "stderr_tail": proc.stderr[-1500:],
        "report_failure_lines": failed,
    }


def lines(r: dict[str, Any]) -> list[str]:
    p = r.get("paper")
    return [f"{'gimbal-ws paper':34s} {p['wall_s']:.0f} s (exit {p['exit_code']})"] if p else []
