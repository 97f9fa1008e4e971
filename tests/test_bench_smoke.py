"""The benchmark suite (``python -m bench``): its quick run measures this tree against a baseline
tree and writes well-formed results; its statistics pair A with B round by round; a bad subject is
refused. Not a timed test: figures are only checked to be measured (finite, positive, paired)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from run_procs import run_bounded

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench import harness  # noqa: E402 - bench/ is a package at the repository's root
from bench.__main__ import markdown  # noqa: E402

OWN_S = 120  # the quick startup subject's own time, both trees
HARD_S = 900  # wall time however loaded the machine: past this it hangs


def _positive(x: object) -> bool:
    return isinstance(x, float) and math.isfinite(x) and x > 0


@pytest.mark.timeout(HARD_S + 60)
def test_quick_startup_against_a_baseline_tree(tmp_path: Path) -> None:
    """This checkout measured against itself as the baseline (``--baseline-dir``: no build): each
    case has one run per tree, and the ratio of the pair."""
    out = tmp_path / "results.json"
    argv = [
        sys.executable,
        "-m",
        "bench",
        "--quick",
        "--only",
        "startup",
        "--baseline-dir",
        str(ROOT),
        "--out",
        str(out),
    ]
    proc = run_bounded(argv, OWN_S, HARD_S, cwd=ROOT)
    assert proc.returncode == 0, f"{proc}: {proc.stderr[-2000:]}"
    r = json.loads(out.read_text())
    assert set(r["trees"]) == {"A", "B"} and r["quick"] and r["pairs"] == 1
    cases = {k: v for k, v in r["subjects"]["startup"].items() if isinstance(v, dict)}
    assert {"cli --help", "graph start+stop composed"} <= set(cases)
    for name, case in cases.items():
        assert [len(case["runs"][t]) for t in ("A", "B")] == [1, 1], name
        assert all(run["code"] == 0 for t in ("A", "B") for run in case["runs"][t])
        for figure in ("wall_s", "cpu_s"):
            assert _positive(case[figure]["A"]["median"]) and _positive(case[figure]["A/B"]["median"]), name
    assert "| startup | cli --help |" in proc.stdout


def test_pairs_are_ratioed_round_by_round() -> None:
    stats = harness.pair_stats([2.0, 4.0, 3.0], [1.0, 4.0, 1.0])
    assert stats["A"] == {"min": 2.0, "median": 3.0, "max": 4.0}
    assert stats["B"]["median"] == 1.0
    assert stats["A/B"] == {"min": 1.0, "median": 2.0, "max": 3.0}  # 2/1, 4/4, 3/1: not 3 / 1
    assert "A/B" not in harness.pair_stats([1.0], [])


def test_a_command_is_timed_with_its_children() -> None:
    code = "import subprocess, sys; subprocess.run([sys.executable, '-c', 'sum(range(3_000_000))'])"
    sample = harness.run_timed([sys.executable, "-c", code], {}, ROOT, timeout=60)
    assert sample.code == 0 and sample.wall_s > 0
    assert sample.cpu_s > 0.02  # the child's loop counts: os.wait4 takes what the process reaped


def test_a_process_trees_memory_is_the_sum_of_its_processes() -> None:
    hold = "import time; b = bytearray(150 * 2**20); b[::4096] = b'x' * len(b[::4096]); time.sleep(1.5)"
    # Bare interpreters (-I -S: no site, no .pth start-up hooks), so each process is its buffer and
    # little more; and measured from a small fresh parent: a forked child starts with its parent's
    # resident set, which inside a test session (hundreds of MiB) would pass for the child's own.
    code = (
        "import subprocess, sys; "
        f"ps = [subprocess.Popen([sys.executable, '-I', '-S', '-c', {hold!r}]) for _ in range(2)]; "
        "[p.wait() for p in ps]"
    )
    measure = (
        "import sys; from pathlib import Path; from bench import harness; "
        f"s = harness.run_timed([sys.executable, '-I', '-S', '-c', {code!r}], {{}}, Path('.'), 60,"
        " tree_rss=True); "
        "b = harness.run_timed([sys.executable, '-I', '-S', '-c', 'pass'], {}, Path('.'), 60); "
        "print(s.code, s.max_rss_mib, s.tree_rss_mib, b.tree_rss_mib)"
    )
    out = subprocess.run(
        [sys.executable, "-c", measure], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    code_, max_rss, tree_rss, bare_tree = out.stdout.split()
    assert code_ == "0" and tree_rss != "None"
    assert float(max_rss) < 250  # the largest single process: one child
    assert float(tree_rss) > 300  # both children (and the parent) at once
    assert bare_tree == "None"  # measured only when asked


def test_the_step_rtf_is_read_from_the_summary_table() -> None:
    from bench.commands import step_rtf

    table = (
        "run   channel  OS %  rise s settle s   ss err  rms err  unit  jit µrad RTF step RTF run   status\n"
        "-----\n"
        "test1_S3__cascade  elevation  0.0  0.115  0.214  -0.000  0.352 deg/s  1.0  36.5  6.4  ok\n"
        "test1_S3__cascade  azimuth    0.0  0.169  0.335  -0.001  0.257 deg/s  83.5  36.5  6.4  ok\n"
    )
    assert step_rtf(table) == {"step_rtf": 36.5}
    with pytest.raises(ValueError):
        step_rtf("no table here")


def test_the_markdown_table_gives_each_case_its_ratio() -> None:
    case = {
        "wall_s": harness.pair_stats([1.0, 1.2], [2.0, 2.0]),
        "cpu_s": harness.pair_stats([0.5, 0.5], [1.0, 1.0]),
        "step_rtf": harness.pair_stats([3.0, 3.0], [1.5, 1.5]),
    }
    r = {
        "trees": {"A": {"commit": "a" * 40}, "B": {"commit": "b" * 40, "rev": "base"}},
        "subjects": {"graph": {"load_at_start": [1, 1, 1], "run": case}, "paper": {"error": "boom"}},
    }
    text = markdown(r)
    assert "| graph | run | 1.1 s | 2 s | 0.55 (0.50–0.60) | 0.50 (0.50–0.50) |" in text
    assert "step_rtf A 3, B 1.5, A/B 2.00 (2.00–2.00)" in text
    assert "| paper | not measured: boom |" in text


def test_figures_derived_from_a_rounds_cases_are_paired(tmp_path: Path, monkeypatch) -> None:
    """A group's derived figures (the composed step's CPU: the long run's CPU less the short run's,
    per step) come from the same tree's same round, and are paired A with B like the times."""
    from bench import graph

    cpu = {"A": {20.0: 3.0, 0.1: 1.0}, "B": {20.0: 5.0, 0.1: 1.0}}

    def run_timed(argv, env, cwd, timeout, tree_rss=False):
        label = "A" if cwd == tmp_path / "a" else "B"
        duration = float(argv[argv.index("--set") + 1].split("=")[1].split()[0])
        table = "test1_S3__cascade  elevation  0.0 0.1 0.2 0.0 0.3 deg/s 1.0  9.5  5.0  ok\n"
        return harness.Sample(duration / 4, cpu[label].get(duration, 9.0), 100.0, 0, stdout=table)

    monkeypatch.setattr(harness, "run_timed", run_timed)
    trees = [harness.Tree("A", tmp_path / "a", "a" * 40), harness.Tree("B", tmp_path / "b", "b" * 40)]
    (group,) = graph.groups(quick=False)
    got = harness.measure_group(group, trees, harness.Settings(2, 0, tmp_path / "s", log=lambda _: None))
    step = got[graph.COMPOSED]["cpu_per_step_us"]
    assert step["A"]["median"] == pytest.approx(2.0 / 19900 * 1e6)
    assert step["B"]["median"] == pytest.approx(4.0 / 19900 * 1e6)
    assert step["A/B"]["median"] == pytest.approx(0.5)
    assert got[graph.PER_NODE]["run_rtf"]["A"]["median"] == pytest.approx(4.0)
    assert "cpu_per_step_us" not in got[graph.SHORT]


def test_unknown_subject_is_refused(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "bench", "--only", "engine,warp", "--out", str(tmp_path / "r.json")],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
    )
    assert proc.returncode == 2 and "warp" in proc.stderr
    assert not (tmp_path / "r.json").exists()
