"""gimbal-ws tune against its starting values: a search that cannot beat them hands them back (screen,
report.md, best.yaml with the reason), one wall time alike on screen and in report.md, and
best.yaml's header commands work as written from the directory the tuning ran in."""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pandas as pd
import pytest

from gimbal_ws.cli import main
from gimbal_ws.rundata.paramfile import settings_from_param_file
from gimbal_ws.tune.evaluate import evaluate, starting_values
from gimbal_ws.tune.spec import load_tune

REPO = Path(__file__).resolve().parents[1]
KP = "controller.elevation.outer.kp"
KI = "controller.elevation.inner.kp"

# The user's layout: studies/x.yaml names ../scenarios/test2_a2.yaml. Elevation's outer kp only,
# on choices that are far from the scenario's 0.09; the fixed settings shorten the run.
TUNE = """version: 1
name: start
scenario: ../scenarios/test2_a2.yaml
seed: 3
start_trial: {start_trial}
set:
  duration: 0.2 s
  plant.inner.cg_offset: 0.00076
parameters:
  controller.elevation.outer.kp: {{choices: {choices}}}
objective:
  minimize: elevation.rms_error
constraints:
  margins:
    phase_margin_deg: {{min: 30}}
"""
WORSE = [0.01, 0.012]  # both far below the scenario's 0.09: slower, larger error (checked below)


def layout(tmp_path: Path, start_trial: bool, choices: list[float]) -> Path:
    (tmp_path / "scenarios").mkdir()
    shutil.copy(REPO / "scenarios" / "test2_a2.yaml", tmp_path / "scenarios")
    (tmp_path / "studies").mkdir()
    path = tmp_path / "studies" / "start.yaml"
    path.write_text(TUNE.format(start_trial=str(start_trial).lower(), choices=choices))
    return path


def header(best: Path) -> list[str]:
    return [ln[2:] for ln in best.read_text().splitlines() if ln.startswith("# ")]


@pytest.mark.parametrize("start_trial", [False, True])
def test_a_search_that_cannot_beat_the_start_hands_back_the_starting_values(
    tmp_path: Path, monkeypatch, capsys, start_trial: bool
) -> None:
    choices = [*WORSE, 0.09] if start_trial else WORSE
    tune = load_tune(layout(tmp_path, start_trial, choices))
    start = evaluate(tune, starting_values(tune))
    assert start.feasible and starting_values(tune) == {KP: 0.09}
    for kp in WORSE:  # the precondition: every other choice is feasible and worse
        r = evaluate(tune, {KP: kp})
        assert r.feasible and r.objective > start.objective, (kp, r.objective, start.objective)

    monkeypatch.chdir(tmp_path)
    assert main(["tune", "studies/start.yaml", "--trials", "3", "--no-progress"]) == 0
    out = capsys.readouterr().out
    best = Path("tune_out/start/best.yaml")
    frame = pd.read_csv(best.parent / "trials.csv")
    assert len(frame) == 3  # the start, when it runs as trial 0, is one of the --trials
    assert (frame["trial"][0] == 0 and frame[KP][0] == 0.09) == start_trial
    line = "no trial beat the starting values"
    if start_trial:
        line += f" (trial 0, objective {start.objective:.5g})"
    assert f"{line}" in out and "best.yaml holds the starting values" in out, out
    assert f"{line}" in (best.parent / "report.md").read_text()
    assert f"{line}" in header(best)[0] and header(best)[1].startswith("the starting values: minimize")
    settings = settings_from_param_file(best)
    assert [(s.key, s.value) for s in settings] == [(KP, 0.09)]


def test_a_trial_that_beats_the_start_is_best_and_says_so(tmp_path: Path, monkeypatch, capsys) -> None:
    tune = load_tune(layout(tmp_path, True, [0.09, 0.12]))
    start, other = evaluate(tune, {KP: 0.09}), evaluate(tune, {KP: 0.12})
    assert other.feasible and other.objective < start.objective  # the precondition
    monkeypatch.chdir(tmp_path)
    assert main(["tune", "studies/start.yaml", "--trials", "4", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert f"objective {other.objective:.5g} (starting values {start.objective:.5g})" in out, out
    assert "beat" not in out
    assert [(s.key, s.value) for s in settings_from_param_file("tune_out/start/best.yaml")] == [(KP, 0.12)]


def test_nothing_feasible_is_said_in_one_line_and_writes_no_best_yaml(
    tmp_path: Path, monkeypatch, capsys
) -> None:
    path = layout(tmp_path, False, WORSE)
    path.write_text(path.read_text().replace("phase_margin_deg: {min: 30}", "phase_margin_deg: {min: 89}"))
    monkeypatch.chdir(tmp_path)
    assert main(["tune", "studies/start.yaml", "--trials", "2", "--no-progress"]) == 1
    out = capsys.readouterr().out
    assert "no feasible trial, and the starting values are infeasible too: no best.yaml" in out, out
    assert not Path("tune_out/start/best.yaml").exists()
    report = Path("tune_out/start/report.md").read_text()
    assert "**Result:** no feasible trial, and the starting values are infeasible too" in report


def test_one_wall_time_alike_on_screen_and_in_the_report(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    layout(tmp_path, True, [*WORSE, 0.09])
    assert main(["tune", "studies/start.yaml", "--trials", "2", "--no-progress"]) == 0
    screen = re.search(r"^2 trials (in [0-9.]+ s)", capsys.readouterr().out, re.M)
    assert screen is not None
    report = Path("tune_out/start/report.md").read_text()
    assert re.findall(r"in [0-9.]+ s", report) == [screen.group(1)], report
    # resumed to more trials: the time is this command's, and it says how many trials it ran
    assert main(["tune", "studies/start.yaml", "--trials", "3", "--resume", "--no-progress"]) == 0
    screen = re.search(r"^3 trials (in [0-9.]+ s \(1 of the trials run by this command\))",
                       capsys.readouterr().out, re.M)  # fmt: skip
    assert screen is not None
    assert screen.group(1) in Path("tune_out/start/report.md").read_text()


def test_best_yaml_header_commands_work_as_written_where_the_tuning_ran(
    tmp_path: Path, monkeypatch, capsys
) -> None:
    layout(tmp_path, True, [*WORSE, 0.09])
    monkeypatch.chdir(tmp_path)
    assert main(["tune", "studies/start.yaml", "--trials", "2", "--no-progress"]) == 0
    lines = header(Path("tune_out/start/best.yaml"))
    run = next(ln for ln in lines if ln.lstrip().startswith("a scenario:")).split(":", 1)[1].strip()
    argv = shlex.split(run)
    assert argv[:5] == ["gimbal-ws", "run", "scenarios/test2_a2.yaml", "--loop", "cascade"], argv
    assert argv[-2:] == ["--set", "tune_out/start/best.yaml"], argv
    assert "duration=0.2 s" in argv and "plant.inner.cg_offset=0.00076" in argv, argv
    capsys.readouterr()
    assert main([*argv[1:], "--engine", "core", "--out", "run", "--no-progress"]) == 0, capsys.readouterr()
    nodes = next(ln for ln in lines if ln.lstrip().startswith("the nodes:"))
    assert nodes.endswith("--params-file tune_out/start/best.yaml"), nodes
    # with --out elsewhere (absolute), the header names it so
    other = tmp_path / "elsewhere dir"
    assert main(["tune", "studies/start.yaml", "--trials", "1", "--out", str(other), "--no-progress"]) == 0
    run = next(ln for ln in header(other / "best.yaml") if "a scenario:" in ln)
    assert shlex.split(run.split(":", 1)[1])[-1] == str(other / "best.yaml")
