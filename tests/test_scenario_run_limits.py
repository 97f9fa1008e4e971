"""A scenario that cannot do what it says is refused at load (validate and run: exit 2, one line,
file:line: field: expected), not run: a timed event at or after the run's end (it would never
happen), and a control rate whose substep the plant's stiffest spring-damper cannot take (the
plant's own check, gimbal_plant.plant.checked_substep, made at load)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from gimbal_plant.params import ParameterError, PlantParams
from gimbal_plant.plant import GimbalPlant

from gimbal_ws.cli import main
from gimbal_ws.scenario import ScenarioError, load_scenario, load_scenario_text
from gimbal_ws.scenario.settings import parse_assignment

HEAD = "version: 1\nname: late\nduration: 3 s\n"  # the events below start on line 4 or later

STEP = "{step: {at: 5 s, to: 10 deg/s}}"
SUM = "sum:\n        - 1 deg/s\n        - {step: {at: 4 s, to: 2 deg/s}}"
# (text after HEAD, field, its line, the event's start in s)
EVENTS = [
    (f"commands:\n  elevation:\n    rate: {STEP}\n", "commands.elevation.rate.step.at", 6, 5),
    ("commands:\n  azimuth:\n    rate:\n      ramp: {start: 3 s, slope: 1 deg/s^2}\n",
     "commands.azimuth.rate.ramp.start", 7, 3),
    (f"commands:\n  elevation:\n    rate:\n      {SUM}\n", "commands.elevation.rate.sum[1].step.at", 9, 4),
    ("mode: tracking\ncommands:\n  azimuth:\n    angle: {step: {at: 3.5 s, to: 10 deg}}\n",
     "commands.azimuth.angle.step.at", 7, 3.5),
    ("base:\n  angular_rate:\n    k: {step: {at: 6 s, to: 5 deg/s}}\n", "base.angular_rate.k.step.at", 6, 6),
    ("base:\n  linear_accel:\n    i:\n      ramp: {start: 4 s, slope: 1 m/s^3}\n",
     "base.linear_accel.i.ramp.start", 7, 4),
    ("disturbance_torque:\n  elevation: {step: {at: 3 s, to: 0.01 N m}}\n",
     "disturbance_torque.elevation.step.at", 5, 3),
    ("faults:\n  - {kind: gyro_stuck, at: 3 s, duration: 0.1 s}\n", "faults[0].at", 5, 3),
]  # fmt: skip
LATE = "s is not before the run's end (duration 3 s): it would never happen"


@pytest.mark.parametrize(("text", "field", "line", "at"), EVENTS, ids=[e[1] for e in EVENTS])
def test_an_event_at_or_after_the_end_is_refused_at_its_line(
    text: str, field: str, line: int, at: float
) -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(HEAD + text, source="late.yaml")
    err = info.value
    assert str(err) == f"late.yaml:{line}: {field}: {at:g} {LATE}"
    # the same event within the run is a good scenario
    load_scenario_text(HEAD.replace("3 s", "7 s") + text, source="early.yaml")


def test_every_late_event_is_one_line_in_file_order() -> None:
    text = HEAD + (
        "commands:\n  elevation:\n    rate: {step: {at: 4 s, to: 1 deg/s}}\n"
        "  azimuth:\n    rate: {ramp: {start: 3 s, slope: 1 deg/s^2}}\n"
        "base:\n  angular_rate:\n    k: {step: {at: 1 s, to: 5 deg/s}}\n"
        "faults:\n  - {kind: gyro_stuck, at: 3.1 s}\n  - {kind: gyro_stuck, at: 2 s}\n"
    )
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(text, source="late.yaml")
    assert [(e.line, e.field) for e in info.value.errors] == [
        (6, "commands.elevation.rate.step.at"), (8, "commands.azimuth.rate.ramp.start"), (13, "faults[0].at")
    ]  # fmt: skip


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "gimbal_ws.cli", *args], capture_output=True, text=True, timeout=60
    )


def test_validate_refuses_a_late_step_with_exit_2_and_one_line(tmp_path: Path) -> None:
    path = tmp_path / "late.yaml"
    path.write_text(HEAD + EVENTS[0][0])
    res = _cli("validate", str(path))
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr.splitlines() == [
        f"gimbal-ws validate: error: {path}:6: commands.elevation.rate.step.at: 5 s is not before the run's"
        " end (duration 3 s): it would never happen"
    ]


def test_a_setting_that_moves_the_end_before_an_event_is_the_settings_mistake(tmp_path: Path) -> None:
    path = tmp_path / "early.yaml"
    path.write_text(HEAD + EVENTS[0][0].replace("5 s", "2 s"))
    assert load_scenario(path).duration == 3.0
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, settings=[parse_assignment("duration=1.5 s")])
    assert str(info.value) == (
        f"--set duration=1.5 s: duration: 1.5 s ends the run before commands.elevation.rate.step.at"
        f" (2 s at {path}:6)"
    )
    with pytest.raises(ScenarioError) as info:  # a setting of the event itself names that setting
        load_scenario(path, settings=[parse_assignment("commands.elevation.rate.step.at=4 s")])
    assert str(info.value).startswith(
        "--set commands.elevation.rate.step.at=4 s: commands.elevation.rate.step.at: 4 s"
    )


SLOW = "version: 1\nname: slow\nduration: 3 s\ncontrol_rate: 10 Hz\n"
STOP_RULE = "limits.elevation: stop too stiff for the substep 0.1 s (|lambda| h = 18.65 > 1.0)"


def test_a_control_rate_too_slow_for_the_stops_is_refused_at_control_rate() -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(SLOW, source="slow.yaml")
    assert str(info.value) == (
        f"slow.yaml:4: control_rate: overrides.plant.{STOP_RULE}: lower stop_stiffness/stop_damping or"
        " set integrator.substeps >= 19"
    )
    fixed = SLOW + "overrides:\n  plant:\n    integrator.substeps: 19\n"
    assert load_scenario_text(fixed).dt == 0.1
    # a stop the file makes stiffer is refused where it is written
    stiff = "version: 1\nname: stiff\nduration: 1 s\noverrides:\n  plant:\n    limits:\n      elevation:\n"
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(stiff + "        stop_stiffness: 1e7\n", source="stiff.yaml")
    assert str(info.value).startswith("stiff.yaml:8: overrides.plant.limits.elevation.stop_stiffness: ")
    assert "limits.elevation: stop too stiff for the substep 0.001 s" in str(info.value)
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(
            "version: 1\nname: x\nduration: 1 s\n", settings=[parse_assignment("control_rate=100 Hz")]
        )
    assert str(info.value).startswith(
        "--set control_rate=100 Hz: control_rate: overrides.plant.limits.elevation:"
    )


@pytest.mark.parametrize("rate", [100.0, 150.0, 200.0, 1000.0])
def test_the_load_refuses_exactly_what_the_built_plant_refuses(rate: float) -> None:
    text = f"version: 1\nname: r\nduration: 1 s\ncontrol_rate: {rate:g} Hz\n"
    try:
        GimbalPlant(PlantParams()).substep_length(1.0 / rate)
    except ParameterError:
        with pytest.raises(ScenarioError, match="stop too stiff"):
            load_scenario_text(text)
    else:
        load_scenario_text(text)


def test_validate_and_run_refuse_a_slow_control_rate_with_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "slow.yaml"
    path.write_text(SLOW)
    res = _cli("validate", str(path))
    assert res.returncode == 2 and res.stdout == "" and len(res.stderr.splitlines()) == 1
    assert res.stderr.startswith(
        f"gimbal-ws validate: error: {path}:4: control_rate: overrides.plant.{STOP_RULE}"
    )
    assert main(["run", str(path), "--engine", "core", "--no-progress", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{path}:4: control_rate: " in err
    assert not (tmp_path / "out").exists()  # refused before anything ran


def test_a_stabilized_start_at_gimbal_lock_is_refused_at_start() -> None:
    lock = (
        "version: 1\nname: lock\nduration: 1 s\nstart: stabilized\nbase:\n  angular_rate:\n    i: 5 deg/s\n"
    )
    lock += "overrides:\n  plant:\n    initial.elevation: 1.5707963267948966\n"
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(lock, source="lock.yaml")
    assert str(info.value) == (
        "lock.yaml:4: start: stabilized: a stabilized start is undefined at elevation ±90 deg (gimbal lock):"
        " initial.elevation is 1.5708 rad"
    )
    assert load_scenario_text(lock.replace("1.5707963267948966", "0.5")).spec.start == "stabilized"
    assert load_scenario_text(lock.replace("stabilized", "locked")).spec.start == "locked"
