"""Smoke run of bench/run_bench.py in its tiny configuration: it runs and writes well-formed results;
the statistics of single benchmarks (bench/bench_<name>.py).

Not a timed test: the figures are only checked to be measured (finite, positive, consistent counts).
"""

from __future__ import annotations

import importlib
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from run_procs import run_bounded

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "bench" / "run_bench.py"


def _bench_module(name: str):
    """bench/<name>.py, imported as run_bench imports it (bench/ on the path)."""
    if str(SCRIPT.parent) not in sys.path:
        sys.path.insert(0, str(SCRIPT.parent))
    return importlib.import_module(name)


def _positive(x: float) -> bool:
    return isinstance(x, float) and math.isfinite(x) and x > 0


OWN_S = 110  # the quick bench's own time (the loop from numba's cache; the compile is the full bench's)
HARD_S = 900  # wall time however loaded the machine: past this it hangs


@pytest.mark.timeout(HARD_S + 60)
def test_quick_bench_writes_well_formed_results(tmp_path: Path) -> None:
    out = tmp_path / "results.json"
    # Bounded by its own time, not the machine's queue: on a loaded 2-core machine the compiles
    # alone took ~100 s of wall time each (run_procs.run_bounded subtracts the time it waited for a CPU)
    proc = run_bounded(
        [sys.executable, str(SCRIPT), "--quick", "--sections", "engine,recorder", "--out", str(out)],
        OWN_S,
        HARD_S,
    )
    assert proc.returncode == 0, f"{proc}: {proc.stderr[-2000:]}"
    r = json.loads(out.read_text())
    m = r["machine"]
    assert m["cores"] >= 1 and m["cpu"] and m["python"].count(".") == 2 and m["rclpy"]
    assert len(m["loadavg_at_start"]) == 3
    eng = r["engine"]
    for key in ("engine", "engine_recorded"):
        assert _positive(eng[key]["rtf"]), eng[key]
        (run,) = eng[key]["runs"]
        assert run["n_steps"] == round(eng["duration_s"] * 1000)
        assert len(run["loadavg"]) == 3
    rows = r["recorder"]["rows"]
    assert [row["topics"] for row in rows] == [1, 11]
    for row in rows:
        assert row["messages"] == row["topics"] * r["recorder"]["messages_per_topic"]
        assert _positive(row["cpu_us_per_msg"]) and _positive(row["wall_us_per_msg"])
    assert "engine" in proc.stdout and "recorder 11 topics" in proc.stdout


def test_unknown_section_is_refused(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--sections", "engine,warp", "--out", str(tmp_path / "r.json")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and "warp" in proc.stderr
    assert not (tmp_path / "r.json").exists()


def test_jitter_statistics() -> None:
    bench = _bench_module("bench_realtime")
    # Intervals of 1000 us except one 1300 us and one 700 us: deviations 0 (x98), 300 (x2).
    intervals_ns = [1_000_000] * 98 + [1_300_000, 700_000]
    j = bench.jitter(intervals_ns, 1000.0)
    assert j["samples"] == 100
    assert j["jitter_p50_us"] == pytest.approx(0.0, abs=1e-9)
    assert j["jitter_max_us"] == pytest.approx(300.0)
    assert 0.0 < j["jitter_p99_us"] <= 300.0
    assert j["period_mean_us"] == pytest.approx(1000.0)


def test_pyspy_raw_parsing(tmp_path: Path) -> None:
    bench = _bench_module("bench_profile")
    raw = tmp_path / "raw.txt"
    raw.write_text(
        "main (a.py:1);spin (b.py:2);publish (publisher.py:9) 6\n"
        "main (a.py:1);spin (b.py:2);step (plant.py:3) 3\n"
        "main (a.py:1) 1\n"
    )
    top = bench.pyspy_top(raw, 5)
    assert top["samples"] == 10
    self_share = {e["function"]: e["share"] for e in top["self"]}
    assert self_share == {"publish (publisher.py)": 0.6, "step (plant.py)": 0.3, "main (a.py)": 0.1}
    incl = {e["function"]: e["share"] for e in top["inclusive"]}
    assert incl["main (a.py)"] == 1.0 and incl["spin (b.py)"] == 0.9


def test_speed_table_reports_each_target_beside_its_baseline() -> None:
    """bench/speed.py's report: baseline and new medians, their ratio, the target and whether met;
    then the issue's own figure, the target as a ratio to it, and whether new/baseline meets it."""
    sys.path.insert(0, str(SCRIPT.parent))
    import speed  # bench/speed.py
    from tables import format_table

    r = {
        "help_s": {"baseline x": {"median": 1.0}, "new": {"median": 0.2}},
        "graph_rtf": {"baseline x": {"median": 0.8}, "new": {"median": 0.9}},
        "composed_rtf": {"baseline x": {"median": 0.4}, "new": {"median": 1.4}},
        "engine_run_s": {"baseline x": {"median": 16.0}, "new": {"median": 2.4}},
    }
    rows = {row[0]: row for row in speed.table(r)}
    help_row = rows["gimbal-ws --help"]
    assert help_row[:7] == ["gimbal-ws --help", "s", "1", "0.2", "0.20", "≤ 0.3", "yes"]
    assert help_row[7:] == ["1", "≤ 0.3", "yes"]
    graph = rows["run, graph one process per node, whole process"]
    assert graph[5:] == ["≥ 1", "no", "0.83", "≥ 1.2", "no"]  # 1.125x of the baseline: short of 1.2x
    composed = rows["run, graph composed, whole process"]
    assert composed[6] == "no" and composed[-1] == "yes"  # 1.4 < 2, but 3.5x ≥ 2 / 1.35
    engine = rows["run --engine core, 20 s, recorded, whole process"]
    assert engine[-2:] == ["≤ 0.263 (goal 0.175)", "yes (goal yes)"]  # 0.15 of the baseline
    text = format_table(speed.TABLE_HEADER, list(rows.values()))
    assert len(text.splitlines()) == 2 + len(rows) and "gimbal-ws --help" in text


def test_verbs_table_has_the_daemon_and_the_fallback_beside_the_baseline() -> None:
    verbs = _bench_module("bench_verbs")

    def run(wall: float) -> dict:
        return {"wall_s": wall, "cpu_s": wall / 4, "code": 0, "complete": True}

    names = ("baseline x", "new", "new" + verbs.NO_DAEMON)
    graphs = {}
    for graph in names[:2]:
        rows = {f"{v} | {t}": run(2.0 if t == names[0] else 0.5) for v in verbs.VERBS for t in names}
        graphs[graph] = {"load_before": 1.0, **rows, "phases": {"daemon: connect": 0.01}}
    result = {
        "rounds": [{"graphs": graphs, "empty": {"load_before": 1.0, names[0]: run(2.0), "new": run(1.0)}}]
    }
    result["summary"] = verbs.summary(result, names[0], "new")
    table = verbs.table(result)
    assert len(table) == 2 * 3 * len(verbs.VERBS) + 2
    daemon = [r for r in table if r[1] == "new" and r[2] == "new"]
    assert daemon and all(r[5] == "4.00x" and r[6] == "1/1" for r in daemon)
    assert any(r[2] == "new --no-daemon" for r in table)
    assert verbs.phase_table(result) == [["daemon: connect", "0.010"]]
