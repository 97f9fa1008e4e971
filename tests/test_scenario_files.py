"""Shipped scenarios validate and resolve; malformed files are refused with file, line and field."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gimbal_ws.common.errors import UserError
from gimbal_ws.scenario import (
    PAPER_SCENARIOS,
    ScenarioError,
    list_scenarios,
    load_scenario,
    load_scenario_set,
    paper_scenario_paths,
)
from gimbal_ws.scenario.replay import read_imu_csv, write_imu_csv

REPO = Path(__file__).resolve().parents[1]
DEG = math.pi / 180


def test_every_shipped_scenario_validates() -> None:
    files = list_scenarios(REPO / "scenarios")
    assert len(files) >= 14
    scenarios = load_scenario_set([REPO / "scenarios"])
    assert {p.stem for p in files} == {s.name for s in scenarios}
    assert [p.stem for p in paper_scenario_paths(REPO / "scenarios")] == list(PAPER_SCENARIOS)


def test_paper_scenarios_resolve_to_the_papers_numbers() -> None:
    s4 = load_scenario(REPO / "scenarios/test1_S4.yaml")
    b = s4.base_motion().sample(1.0)
    assert b.omega == pytest.approx((15 * DEG,) * 3) and b.linear_accel == (0.0, 0.0, 0.0)
    assert s4.commands().sample(0.0)[:2] == pytest.approx((10 * DEG, 10 * DEG))
    assert s4.loops == ["traditional", "cascade"] and s4.n_steps == 3000
    a4 = load_scenario(REPO / "scenarios/test2_a4.yaml")
    b = a4.base_motion().sample(0.5)
    assert b.omega == pytest.approx((5 * DEG, 10 * DEG, 15 * DEG))
    assert b.linear_accel == pytest.approx((400 * 9.80665, 0.0, 0.0))
    assert a4.overrides["plant"]["inner.cg_offset"] == 0.00076
    tr = load_scenario(REPO / "scenarios/tracking_a2.yaml")
    cmd = tr.commands().sample(0.1)
    assert math.isnan(cmd[0]) and cmd[2:] == pytest.approx((10 * DEG, 10 * DEG))
    res = tr.resolved_overrides("cascade")["controller"]
    assert (
        res["structure"] == "cascade" and res["mode"] == "tracking" and res["tracking.time_constant"] == 0.08
    )


def test_shipped_imu_log_is_the_generators_output(tmp_path: Path) -> None:
    sys.path.insert(0, str(REPO / "scenarios/data"))
    try:
        import make_vehicle_imu
    finally:
        sys.path.pop(0)
    t, omega, accel = make_vehicle_imu.vehicle_imu()
    shipped = read_imu_csv(REPO / "scenarios/data/vehicle_imu.csv")
    assert np.allclose(shipped, np.column_stack([t, omega, accel]), rtol=1e-8, atol=1e-12)


def test_csv_replay_round_trip(tmp_path: Path) -> None:
    t = np.linspace(0.0, 1.0, 51)
    omega = np.column_stack([np.sin(t), 2 * t, -(t**2)])
    accel = np.column_stack([np.cos(t), 0 * t + 3.0, -9.8 + t])
    write_imu_csv(tmp_path / "log.csv", t + 5.0, omega, accel)  # log clock starts at 5 s
    for frame, sign in (("frd", (1, 1, 1)), ("flu", (1, -1, -1))):
        (tmp_path / f"r_{frame}.yaml").write_text(
            "version: 1\nname: r\nduration: 0.5\nbase:\n"
            f"  replay: {{csv: log.csv, frame: {frame}, start: 0.2 s}}\n"
        )
        motion = load_scenario(tmp_path / f"r_{frame}.yaml").base_motion()
        for k in (0, 7, 15):  # knots: run time t[k] - 0.2
            s = motion.sample(float(t[k + 10] - 0.2))
            assert s.omega == pytest.approx(tuple(sign * omega[k + 10]), abs=1e-8)
            assert s.linear_accel == pytest.approx(tuple(sign * accel[k + 10]), abs=1e-8)
        mid = motion.sample(0.01)  # halfway between knots 10 and 11: the table's slope
        slope = (omega[11] - omega[10]) / (t[11] - t[10])
        assert mid.omega_dot == pytest.approx(tuple(sign * slope), rel=1e-6)
    (tmp_path / "long.yaml").write_text("version: 1\nname: r\nduration: 2\nbase:\n  replay: {csv: log.csv}\n")
    with pytest.raises(ScenarioError, match="covers 1 s"):
        load_scenario(tmp_path / "long.yaml")


GOOD = """version: 1
name: good
duration: 2 s
commands:
  elevation:
    rate: {step: {at: 0 s, to: 10 deg/s}}
base:
  angular_rate:
    j: {sinusoid: {amplitude: 5 deg/s, frequency: 2 Hz}}
"""

H = "version: 1\nname: x\nduration: 2\n"

# (text, field named in the message, line, words the message must contain)
BAD = [
    ("version: 1\nname: x\nduration: -1 s\n", "duration", 3, "> 0"),
    ("version: 1\nname: x\nduration: [1]\n", "duration", 3, "a time"),
    (H + "control_rate: 0 Hz\n", "control_rate", 4, "> 0"),
    (H + "control_rate: 1000 deg\n", "control_rate", 4, "wrong unit"),
    (H + "loop: cascad\n", "loop", 4, "'cascade'"),
    (H + "mode: track\n", "mode", 4, "'tracking'"),
    ("version: 1\nname: x\nduraton: 2\n", "duraton", 3, "did you mean 'duration'"),
    ("version: 2\nname: x\nduration: 2\n", "version", 1, "version 1"),
    ("name: x\nduration: 2\n", "version", 1, "missing"),
    ("version: 1\nname: x y\nduration: 2\n", "name", 2, "letters"),
    (
        H + "base:\n  angular_rate:\n    i: 5\n",
        "base.angular_rate.i",
        6,
        "missing unit",
    ),
    (
        H + "base:\n  angular_rate:\n    i: 5 g\n",
        "base.angular_rate.i",
        6,
        "wrong unit 'g'",
    ),
    (
        H + "base:\n  angular_rate:\n    i: 5 furlong/s\n",
        "base.angular_rate.i",
        6,
        "unknown unit",
    ),
    (
        H + "base:\n  linear_accel:\n    i: 100 deg/s\n",
        "base.linear_accel.i",
        6,
        "wrong unit",
    ),
    (
        H + "base:\n  angular_rate:\n    q: 1 deg/s\n",
        "base.angular_rate.q",
        6,
        "unknown key",
    ),
    (
        H + "base:\n  angular_rate:\n    j:\n      sinusoid:\n"
        "        amplitude: 5 deg/s\n        frequency: -2 Hz\n",
        "base.angular_rate.j.sinusoid.frequency",
        9,
        "> 0",
    ),
    (
        H + "base:\n  angular_rate:\n    j:\n      sinusoid: {amplitud: 5 deg/s}\n",
        "base.angular_rate.j.sinusoid.amplitud",
        7,
        "did you mean 'amplitude'",
    ),
    (
        H + "base:\n  angular_rate:\n    k:\n      ramp: {slope: 1 deg/s}\n",
        "base.angular_rate.k.ramp.slope",
        7,
        "angular acceleration",
    ),
    (
        H + "base:\n  angular_rate:\n    k:\n      ramp: {slope: 1 deg/s^2, start: 2 s, end: 1 s}\n",
        "base.angular_rate.k.ramp",
        7,
        "before start",
    ),
    (
        H + "base:\n  angular_rate:\n    k: {step: {to: 1 deg/s}, ramp: {slope: 1 deg/s^2}}\n",
        "base.angular_rate.k",
        6,
        "exactly one",
    ),
    (
        H + "base:\n  angular_rate:\n    k:\n      table: {unit: g, points: [[0, 1]]}\n",
        "base.angular_rate.k.table",
        7,
        "wrong unit 'g'",
    ),
    (
        H + "commands:\n  elevation:\n    angle: 5 deg\n",
        "commands.elevation.angle",
        6,
        "tracking",
    ),
    (
        H + "commands:\n  pitch: {rate: 1 deg/s}\n",
        "commands.pitch",
        5,
        "unknown key",
    ),
    (H + "seeds:\n  gyro: -1\n", "seeds.gyro", 5, ">= 0"),
    (H + "seeds:\n  gyro: true\n", "seeds.gyro", 5, "integer"),
    (
        H + "metrics:\n  channels: [roll]\n",
        "metrics.channels[0]",
        5,
        "'elevation'",
    ),
    (
        H + "metrics:\n  settling_band: 2\n",
        "metrics.settling_band",
        5,
        "in (0, 1)",
    ),
    (
        H + "overrides:\n  plant:\n    motor.elevation.resistnce: 1\n",
        "overrides.plant.motor.elevation.resistnce",
        6,
        "did you mean 'motor.elevation.resistance'",
    ),
    (
        H + "overrides:\n  plant:\n    motor:\n      elevation:\n        resistance: -4\n",
        "overrides.plant.motor.elevation.resistance",
        8,
        "> 0",
    ),
    (
        H + "overrides:\n  controller:\n    structure: cascade\n",
        "overrides.controller.structure",
        6,
        "'loop:'",
    ),
    (H + "overrides:\n  motors: {}\n", "overrides.motors", 5, "unknown key"),
    (
        H + "base:\n  replay: {csv: missing.csv}\n",
        "base.replay.csv",
        5,
        "cannot read",
    ),
    (H + "base:\n  replay: {mcap: a.mcap}\n", "base.replay", 5, "topic"),
    (H + "duration: 3\n", "duration", 4, "duplicate key"),
    ("version: 1\nname: x\nduration: 0.0015\n", "duration", 3, "steps"),
    (
        H + "loop: traditional\ninner_feedback: inertial\n",
        "inner_feedback",
        5,
        "cascade",
    ),
]


@pytest.mark.parametrize(("text", "field", "line", "words"), BAD, ids=[b[1] for b in BAD])
def test_malformed_files_are_refused_with_line_and_field(tmp_path: Path, text, field, line, words) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    assert err.field == field
    assert err.line == line
    assert words in err.expected
    lines = str(err).splitlines()  # one per mistake of the file, this one first
    assert len(lines) == len(err.errors) and all(m.startswith(f"{path}:") for m in lines)
    assert lines[0].startswith(f"{path}:{line}: {field}: " if line else f"{path}: ")


@pytest.mark.parametrize(
    ("content", "words"),
    [
        (b"", "empty file"),
        (b"# only a comment\n", "empty file"),
        (b"a: [1, 2\n", "not valid YAML"),
        (b"\x89PNG\r\n\x1a\n\x00\xff", "not a text file"),
        (b"- 1\n- 2\n", "top level must be a mapping"),
        (b"just a string\n", "top level must be a mapping"),
    ],
)
def test_non_scenarios_are_refused(tmp_path: Path, content: bytes, words: str) -> None:
    path = tmp_path / "x.yaml"
    path.write_bytes(content)
    with pytest.raises(UserError, match=words):
        load_scenario(path)


def test_good_file_and_mapping_quantities(tmp_path: Path) -> None:
    (tmp_path / "g.yaml").write_text(GOOD + "    k: {value: 3, unit: rad/s}\n")
    sc = load_scenario(tmp_path / "g.yaml")
    assert sc.base_motion().sample(0.0).omega[2] == 3.0
    assert sc.text.startswith("version: 1") and sc.kind == "rate"


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "gimbal_ws.cli", "validate", *args], capture_output=True, text=True, timeout=60
    )


def test_validate_cli_exit_codes_and_one_line_errors(tmp_path: Path) -> None:
    good = tmp_path / "good.yaml"
    good.write_text(GOOD)
    bad = tmp_path / "bad.yaml"
    bad.write_text(GOOD.replace("to: 10 deg/s", "to: 10 m/s^2"))
    ok = _cli(str(good))
    assert ok.returncode == 0 and ok.stdout.startswith("OK ") and ok.stderr == ""
    res = _cli(str(good), str(bad))
    assert res.returncode == 2
    assert "OK " in res.stdout
    lines = res.stderr.strip().splitlines()
    assert lines[0] == (
        f"gimbal-ws validate: error: {bad}:6: commands.elevation.rate.step.to: wrong unit 'm/s^2' "
        '(a linear acceleration): expected an angular rate with a unit (deg/s or rad/s), e.g. "10 deg/s"'
    )
    assert "Traceback" not in res.stderr and len(lines) == 2
    before = sorted(p.name for p in tmp_path.iterdir())
    _cli(str(bad))
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written


def test_validate_applies_the_settings_a_run_would_be_given_to_each_file(tmp_path: Path) -> None:
    good = tmp_path / "good.yaml"
    good.write_text(GOOD)
    ok = _cli(str(good), "--set", 'duration="0.5 s"', "--set", "plant.motor.elevation.rotor_inertia=2e-5")
    assert ok.returncode == 0 and ", 0.5 s at 1000 Hz)" in ok.stdout, ok.stderr
    res = _cli(str(good), str(good), "--set", "plant.inner.inertia=[1, 1, 5, 0, 0, 0]")
    assert res.returncode == 2 and res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert lines[0].startswith("gimbal-ws validate: error: --set plant.inner.inertia=[1, 1, 5, 0, 0, 0]: ")
    assert "triangle inequality" in lines[0] and lines[-1] == "gimbal-ws validate: 2 of 2 files refused"
    bad_key = _cli(str(good), "--set", "duration")
    assert (
        bad_key.returncode == 2
        and "expected KEY=VALUE" in bad_key.stderr
        and "Traceback" not in bad_key.stderr
    )


def test_no_installed_package_is_a_pydantic_plugin() -> None:
    """gimbal_ws.scenario.schema skips pydantic's look-up of plugins: none may be installed."""
    from importlib.metadata import entry_points

    assert list(entry_points(group="pydantic")) == []
