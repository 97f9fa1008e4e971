"""gimbal-ws tune: tune-file validation, seeded reproducibility, resume after an interrupt,
infeasible trials, an exhaustively searchable case, best.yaml as settings and as a ROS file."""

from __future__ import annotations

import math
from pathlib import Path

import optuna
import pandas as pd
import pytest
from gimbal_common.params import read_ros_params

from gimbal_ws.analysis import linear
from gimbal_ws.cli import main
from gimbal_ws.common.errors import UserError
from gimbal_ws.rundata.paramfile import settings_from_param_file
from gimbal_ws.rundata.runconfig import from_scenario
from gimbal_ws.scenario.loader import load_scenario
from gimbal_ws.tune import search
from gimbal_ws.tune.outputs import trials_frame
from gimbal_ws.tune.spec import load_tune

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "scenarios" / "test2_a2.yaml"

# line 1 version, 2 name, 3 scenario, 4 seed, 5 set:, 6 duration, 7 parameters:, 8-9 the two gains,
# 10 objective:, 11 minimize, then constraints
TUNE = f"""version: 1
name: tiny
scenario: {SCENARIO}
seed: 5
set:
  duration: 0.2 s
parameters:
  controller.elevation.outer.kp: {{low: 0.02, high: 0.5, log: true}}
  controller.elevation.inner.kp: {{low: 5, high: 200, log: true}}
objective:
  minimize: {{elevation.rms_error: 1, azimuth.rms_error: 0.5}}
constraints:
  margins:
    gain_margin_db: {{min: 6}}
    phase_margin_deg: {{min: 45}}
"""


def write(tmp_path: Path, text: str, name: str = "tiny.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def params_of(out: Path) -> list[tuple]:
    frame = pd.read_csv(out / "trials.csv")
    cols = [
        "trial",
        "controller.elevation.outer.kp",
        "controller.elevation.inner.kp",
        "objective",
        "feasible",
    ]
    return [tuple(r) for r in frame[cols].itertuples(index=False)]


def best_text(out: Path) -> str:
    """best.yaml with its own directory (named in its header's commands) left out."""
    return (out / "best.yaml").read_text().replace(str(out), "OUT")


BAD = [
    ("parameters:", "paramters:", "7: paramters: unknown key 'paramters'; did you mean 'parameters'?"),
    ("low: 0.02, high: 0.5", "low: 0.5, high: 0.02",
     "8: parameters.controller.elevation.outer.kp: high must be above low"),
    ("controller.elevation.inner.kp: {low", "duration2: {low",
     "9: parameters.duration2: expected a parameter key"),
    ("elevation.rms_error: 1", "elevation.rms_eror: 1",
     "11: objective.minimize.elevation.rms_eror: expected <channel>.<metric>"),
    ("minimize:", "minimise:", "11: objective.minimise: unknown key 'minimise'; did you mean 'minimize'?"),
    ("gain_margin_db: {min: 6}", "gain_margin: {min: 6}", "14: constraints.margins.gain_margin: unknown key"),
    ("low: 5, high: 200, log: true", "low: -5, high: 200", "9: controller.elevation.inner.kp: "),
    ("seed: 5", "seed: five", "4: seed: expected an integer"),
]  # fmt: skip


@pytest.mark.parametrize(("old", "new", "message"), BAD)
def test_bad_tune_files_are_refused_with_file_line_field(tmp_path: Path, old, new, message, capsys) -> None:
    assert old in TUNE
    path = write(tmp_path, TUNE.replace(old, new))
    message = f"tiny.yaml:{message}"
    with pytest.raises(UserError) as err:
        load_tune(path)
    assert message in str(err.value)
    assert main(["tune", str(path), "--out", str(tmp_path / "o")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_every_mistake_of_a_tune_file_is_reported_at_once(tmp_path: Path) -> None:
    path = write(tmp_path, TUNE.replace("seed: 5", "seed: five").replace("minimize:", "minimise:"))
    with pytest.raises(UserError) as err:
        load_tune(path)
    lines = str(err.value).splitlines()
    assert "tiny.yaml:4: seed: expected an integer" in lines[0], lines
    assert "tiny.yaml:11: objective.minimise: unknown key 'minimise'" in lines[1], lines


def test_seeded_tuning_is_reproducible_and_resumes_to_the_same_trials(tmp_path: Path, monkeypatch) -> None:
    tune = load_tune(write(tmp_path, TUNE))
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    for out in (a, b):
        assert (
            main(["tune", str(tmp_path / "tiny.yaml"), "--trials", "5", "--out", str(out), "--no-progress"])
            == 0
        )
    assert params_of(a) == params_of(b)
    assert best_text(a) == best_text(b)
    for name in ("history.png", "importances.png", "parallel.png", "report.md"):
        assert (a / name).stat().st_size > 0
    assert params_of(a)[0][1:3] == (0.09, 40.0)  # slot 0: the starting values
    # another seed searches elsewhere (the test above can fail)
    assert main(["tune", str(tmp_path / "tiny.yaml"), "--trials", "5", "--seed", "6", "--out", str(c),
                 "--no-progress"]) == 0  # fmt: skip
    assert params_of(c)[1:] != params_of(a)[1:]

    # Ctrl-C during the fourth trial: that trial is failed in the storage, three are done
    calls = {"n": 0}
    real = search.evaluate

    def interrupted(t, params):
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt
        return real(t, params)

    d = tmp_path / "d"
    monkeypatch.setattr(search, "evaluate", interrupted)
    with pytest.raises(KeyboardInterrupt):
        search.optimize(tune, d, 5)
    monkeypatch.setattr(search, "evaluate", real)
    storage = optuna.storages.RDBStorage(search.storage_url(d))
    trials = optuna.load_study(study_name="tiny", storage=storage).get_trials()
    assert [t.state.name for t in trials] == ["COMPLETE"] * 3 + ["FAIL"]
    assert main(["tune", str(tmp_path / "tiny.yaml"), "--trials", "5", "--out", str(d), "--no-progress"]) == 2
    assert main(["tune", str(tmp_path / "tiny.yaml"), "--trials", "5", "--out", str(d), "--resume",
                 "--no-progress"]) == 0  # fmt: skip
    assert params_of(d) == params_of(a)  # the same five trials, as if never interrupted
    assert best_text(d) == best_text(a)


def test_infeasible_trials_are_marked_and_match_the_linear_margins(tmp_path: Path) -> None:
    text = TUNE.replace("{low: 5, high: 200, log: true}", "{low: 20, high: 400, log: true}")
    tune = load_tune(write(tmp_path, text))
    out = tmp_path / "o"
    search.optimize(tune, out, 6)
    study = optuna.load_study(study_name="tiny", storage=search.storage_url(out))
    frame = trials_frame(tune, study.get_trials())
    assert set(frame["feasible"]) == {True, False}
    for t, row in zip(search.finished(study.get_trials()), frame.itertuples(), strict=True):
        settings = tune.settings(t.params)
        config = from_scenario(load_scenario(SCENARIO, settings=settings), "cascade")
        plant, gyro, ctl = config.core_objects()
        model = linear.default_model(ctl[0], gyro, plant, config.dt)
        worst_gm = min(
            m["gain_margin_db"] if m["gain_margin_db"] is not None else math.inf
            for ch in ("elevation", "azimuth")
            for m in linear.loop_margins(ch, "cascade", model).values()
        )
        worst_pm = min(m["phase_margin_deg"] for ch in ("elevation", "azimuth")
                       for m in linear.loop_margins(ch, "cascade", model).values())  # fmt: skip
        feasible = worst_gm >= 6 and worst_pm >= 45
        assert row.feasible == feasible
        # Optuna holds the constraints too: its best trial is feasible, an infeasible trial is not a score
        assert all(v <= 0 for v in t.constraints.values()) == feasible
    assert study.best_trial.number in set(frame[frame["feasible"]]["number"])


def test_no_feasible_trial_is_reported_and_exits_nonzero(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, TUNE.replace("gain_margin_db: {min: 6}", "gain_margin_db: {min: 60}"))
    out = tmp_path / "o"
    assert main(["tune", str(path), "--trials", "2", "--out", str(out), "--no-progress"]) == 1
    assert "no feasible trial" in capsys.readouterr().out
    assert not (out / "best.yaml").exists()
    assert "No feasible trial" in (out / "report.md").read_text()


def test_a_small_grid_is_searched_to_its_exhaustive_optimum(tmp_path: Path) -> None:
    grid = {"kp": [0.03, 0.09, 0.3], "ki": [2.0, 12.5, 60.0]}
    text = (
        TUNE.split("parameters:")[0]
        + f"""start_trial: false
trials: 25
parameters:
  controller.elevation.outer.kp: {{choices: {grid["kp"]}}}
  controller.elevation.outer.ki: {{choices: {grid["ki"]}}}
objective:
  minimize: elevation.rms_error
"""
    )
    tune = load_tune(write(tmp_path, text))
    from gimbal_ws.tune.evaluate import evaluate

    keys = ("controller.elevation.outer.kp", "controller.elevation.outer.ki")
    every = {(kp, ki): evaluate(tune, dict(zip(keys, (kp, ki), strict=True)))
             for kp in grid["kp"] for ki in grid["ki"]}  # fmt: skip
    optimum = min(every, key=lambda k: every[k].objective)
    out = tmp_path / "o"
    search.optimize(tune, out, 25)
    best = search.best(
        optuna.load_study(study_name="tiny", storage=search.storage_url(out)).get_trials(), "minimize"
    )
    assert tuple(best.params.values()) == optimum
    assert best.user_attrs[search.RESULT]["objective"] == every[optimum].objective


def test_best_yaml_is_a_ros_parameter_file_and_scenario_settings(tmp_path: Path) -> None:
    out = tmp_path / "o"
    assert (
        main(["tune", str(write(tmp_path, TUNE)), "--trials", "3", "--out", str(out), "--no-progress"]) == 0
    )
    best = out / "best.yaml"
    flat = read_ros_params(best)  # the nodes' reader: one section of ros__parameters
    frame = pd.read_csv(out / "trials.csv")
    row = frame.loc[frame[frame["feasible"]]["objective"].idxmin()]
    assert flat == {"elevation.outer.kp": row["controller.elevation.outer.kp"],
                    "elevation.inner.kp": row["controller.elevation.inner.kp"]}  # fmt: skip
    settings = settings_from_param_file(best)
    assert [s.key for s in settings] == ["controller.elevation.outer.kp", "controller.elevation.inner.kp"]
    config = from_scenario(load_scenario(SCENARIO, settings=settings), "cascade")
    assert config.controller["elevation.outer.kp"] == row["controller.elevation.outer.kp"]
    # gimbal-ws run takes it with --set
    argv = ["run", str(SCENARIO), "--engine", "core", "--loop", "cascade", "--set", str(best)]
    assert main([*argv, "--set", "duration=0.2 s", "--out", str(tmp_path / "run"), "--no-progress"]) == 0


def test_shipped_tune_files_validate() -> None:
    files = sorted((REPO / "studies").glob("*tune*.yaml"))
    assert files
    for f in files:
        load_tune(f)
