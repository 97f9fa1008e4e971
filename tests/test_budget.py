"""gimbal-ws budget: the sources follow the scenario, a budget of one source equals that run's jitter,
the files it writes, and one clear line (exit 2) for each mistake."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

from gimbal_ws.analysis.metrics import compute_metrics
from gimbal_ws.cli import main
from gimbal_ws.engine.run import run_engine
from gimbal_ws.rundata.runconfig import from_scenario
from gimbal_ws.scenario.loader import ScenarioError, load_scenario
from gimbal_ws.study import budget as bd

REPO = Path(__file__).resolve().parents[1]
HEAD = "version: 1\nname: {name}\nduration: 1 s\nloop: cascade\nmetrics: {{jitter_window: 0.5}}\n"
ARW_ONLY = "overrides:\n  gyro: {arw_deg_per_sqrt_h: 0.5}\nseeds: {gyro: 3}\n"


def _scenario(tmp_path: Path, body: str, name: str = "case"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(HEAD.format(name=name) + body)
    return path


def test_the_sources_follow_the_scenario(tmp_path: Path) -> None:
    assert [s.name for s in bd.error_sources(load_scenario(_scenario(tmp_path, ARW_ONLY)))] == ["gyro_arw"]
    # nothing on: no source (the default gimbal's unbalance needs base motion to act)
    assert bd.error_sources(load_scenario(_scenario(tmp_path, "", "quiet"))) == []
    sight = load_scenario(REPO / "scenarios/sight_tracked_vehicle.yaml")
    names = [s.name for s in bd.error_sources(sight)]
    assert names == [
        "base_angular_vibration", "static_unbalance", "dynamic_unbalance", "friction", "cable_restraint",
        "structural_mode", "gyro_arw", "gyro_bias_instability", "gyro_scale_factor",
    ]  # fmt: skip
    by = {s.name: s for s in bd.error_sources(sight)}
    assert by["friction"].via == by["cable_restraint"].via == "base_angular_vibration"
    assert by["structural_mode"].via == "base_angular_vibration"
    assert dict(by["structural_mode"].off) == {  # the frequency with its unit, as a scenario writes it
        "plant.structure.elevation.frequency": "0 Hz", "plant.structure.elevation.damping_ratio": 0.0,
    }  # fmt: skip
    assert dict(by["cable_restraint"].off) == {
        "plant.cable.azimuth.stiffness": 0.0, "plant.cable.azimuth.damping": 0.0,
        "plant.cable.elevation.stiffness": 0.0, "plant.cable.elevation.damping": 0.0,
    }  # fmt: skip
    # a source's alone-run switches every other source off (but the motion a path transmits)
    cases = {c.label: c for c in bd.cases(list(by.values()), [], list(by.values()))}
    arw = dict(cases["gyro_arw"].settings)
    assert "gyro.arw_deg_per_sqrt_h" not in arw and arw["base.angular_rate"] == {}
    friction = dict(cases["friction"].settings)
    assert "base.angular_rate" not in friction and "plant.motor.azimuth.coulomb_friction" not in friction
    assert (
        friction["plant.cable.elevation.stiffness"] == 0.0
        and cases["friction"].minus == "base_angular_vibration"
    )
    # the cascade-only pick-off noise is a source of a cascade run only
    noisy = "overrides:\n  pickoff: {noise_dps: 0.01}\n"
    assert [s.name for s in bd.error_sources(load_scenario(_scenario(tmp_path, noisy, "pk")))] == [
        "pickoff_noise"
    ]
    trad = _scenario(tmp_path, noisy.replace("pickoff", "gyro").replace("noise_dps", "quantization_dps"), "q")
    assert [s.name for s in bd.error_sources(load_scenario(trad))] == ["gyro_quantization"]


def test_a_base_motion_that_stays_zero_is_no_source(tmp_path: Path) -> None:
    """An axis given as 0 deg/s (or a profile that never leaves 0) moves nothing: no base source,
    and no unbalance made to act by it; the same axis moving is one."""
    unbalanced = "overrides:\n  plant: {inner.cg_offset: 0.001, outer.cg_offset: 0.001}\n"
    still = "base:\n  angular_rate: {i: 0 deg/s, j: {sinusoid: {amplitude: 0 deg/s, frequency: 2 Hz}}}\n"
    still += "  linear_accel: {i: 0 g}\n"
    names = [
        s.name for s in bd.error_sources(load_scenario(_scenario(tmp_path, unbalanced + still, "still")))
    ]
    assert "base_angular_vibration" not in names and "static_unbalance" not in names
    moving = still.replace("amplitude: 0 deg/s", "amplitude: 1 deg/s").replace("i: 0 g", "i: 1 g")
    names = [
        s.name for s in bd.error_sources(load_scenario(_scenario(tmp_path, unbalanced + moving, "moving")))
    ]
    assert names[:2] == ["base_angular_vibration", "static_unbalance"]


def test_a_budget_of_arw_alone_equals_the_arw_run(tmp_path: Path) -> None:
    path = _scenario(tmp_path, ARW_ONLY)
    out = tmp_path / "out"
    assert main(["budget", str(path), "--workers", "1", "--out", str(out), "--no-progress"]) == 0
    frame = pd.read_csv(out / "budget.csv")
    direct = {m["channel"]: m["los_jitter_urad"] for m in compute_metrics(
        run_engine(from_scenario(load_scenario(path), "cascade")))}  # fmt: skip
    rows = frame.set_index("source")
    for ch in ("elevation", "azimuth"):
        assert direct[ch] > 0.1
        assert rows.loc[bd.ALL, f"{ch}_jitter_urad"] == direct[ch]
        assert rows.loc["gyro_arw", f"{ch}_jitter_urad"] == direct[ch]
        assert rows.loc["root sum square of the alone-runs", f"{ch}_jitter_urad"] == direct[ch]
        assert rows.loc[bd.NONE, f"{ch}_jitter_urad"] == 0.0
    assert rows.loc["gyro_arw", "share_pct"] == pytest.approx(100.0)
    md = (out / "budget.md").read_text()
    assert "| gyro_arw |" in md and "add as independent powers" in md
    assert (out / "budget.png").stat().st_size > 1000 and not (out / "partial").exists()


def test_requirement_verdicts(tmp_path: Path, capsys) -> None:
    path = _scenario(tmp_path, ARW_ONLY + "requirement: 1 urad\n")
    out = tmp_path / "out"
    assert main(["budget", str(path), "--workers", "1", "--out", str(out), "--no-progress"]) == 1
    assert "elevation: FAIL" in capsys.readouterr().out
    code = main(["budget", str(path), "--workers", "1", "--out", str(out), "--no-progress",
                 "--requirement", "1 mrad"])  # fmt: skip
    assert code == 0 and "elevation: PASS" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (
            ["--sources", "gyro_arw,friction"],
            "--sources: unknown source 'friction' (this scenario's: gyro_arw)",
        ),
        (["--requirement", "50"], "--requirement 50: missing unit: expected an angle"),
        (["--requirement", "-5 urad"], "--requirement -5 urad: must be > 0"),
        (["--requirement", "50 urad/s"], "--requirement 50 urad/s: wrong unit"),
    ],
)
def test_mistakes_are_one_line_exit_2(tmp_path: Path, capsys, args: list[str], words: str) -> None:
    path = _scenario(tmp_path, ARW_ONLY)
    assert main(["budget", str(path), "--workers", "1", "--out", str(tmp_path / "o"), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err


def test_a_scenario_without_sources_and_a_bad_requirement_field(tmp_path: Path, capsys) -> None:
    assert main(["budget", str(_scenario(tmp_path, "", "quiet")), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "turns on no error source" in err[0]
    with pytest.raises(ScenarioError, match=r"requirement: .*expected an angle"):
        load_scenario(_scenario(tmp_path, "requirement: 50\n", "bad"))
    assert load_scenario(
        _scenario(tmp_path, "requirement: 50 urad\n", "good")
    ).spec.requirement == pytest.approx(50e-6, rel=1e-12)
    assert math.isclose(bd.parse_requirement("0.05 mrad", "x"), 50.0)
