"""The cable restraint (plant.cable.<joint>: a spring and damper about each joint): a restrained joint
with its motor off rings at sqrt(k/J), the spring's energy and the kinetic energy sum to a constant
without damping, it is validated like every plant parameter, and off it changes nothing."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from gimbal_plant.dynamics import body_rates, kinetic_energy
from gimbal_plant.params import ParameterError, PlantParams
from plant_helpers import assert_plant_override_refused

from gimbal_ws.engine.run import run_engine
from gimbal_ws.rundata.runconfig import from_scenario
from gimbal_ws.scenario.loader import load_scenario
from gimbal_ws.scenario.settings import parse_assignment

REPO = Path(__file__).resolve().parents[1]
JOINT = {"azimuth": 0, "elevation": 1}


def _ringing(tmp_path: Path, joint: str, k: float, c: float = 0.0, duration: float = 3.0, extra: str = ""):
    """A still base, the motors open-circuited (a motor_open fault from t = 0: no torque), the joint
    started 10 mrad off its spring's neutral; the engine's traces (compiled loop). ``extra``: more
    plant overrides (lines)."""
    path = tmp_path / f"ring_{joint}.yaml"
    path.write_text(
        "version: 1\nname: cable_ring\n"
        f"duration: {duration} s\nloop: traditional\n"
        "faults:\n  - {kind: motor_open, at: 0 s}\n"
        "overrides:\n  plant:\n"
        f"    cable.{joint}: {{stiffness: {k}, damping: {c}, neutral: 0.02}}\n"
        f"    initial.{joint}: 0.03\n" + extra
    )
    cfg = from_scenario(load_scenario(path), "traditional")
    return cfg, run_engine(cfg, compiled=True)


def _period(t: np.ndarray, x: np.ndarray) -> float:
    """The mean period from the upward zero crossings of x (linear interpolation between samples)."""
    up = np.where((x[:-1] < 0.0) & (x[1:] >= 0.0))[0]
    crossings = t[up] - x[up] * (t[up + 1] - t[up]) / (x[up + 1] - x[up])
    assert len(crossings) >= 4, "too few periods to measure"
    return float((crossings[-1] - crossings[0]) / (len(crossings) - 1))


@pytest.mark.parametrize("joint", ["azimuth", "elevation"])
def test_restrained_joint_rings_at_sqrt_k_over_j(tmp_path: Path, joint: str) -> None:
    k = 2.0
    cfg, tr = _ringing(tmp_path, joint, k)
    q = tr.joint_position[:, JOINT[joint]] - 0.02
    # J about the joint at eps = 0 (the other joint free: the diagonal of M^-1, m12 = A_de = 0 here)
    a, b = PlantParams.from_flat(cfg.plant).body_inertias()
    j = a[1, 1] if joint == "elevation" else b[2, 2] + a[2, 2]
    expected = 2.0 * math.pi / math.sqrt(k / j)
    measured = _period(tr.t, q)
    assert measured == pytest.approx(expected, rel=0.01), (measured, expected)
    assert np.max(np.abs(q)) == pytest.approx(0.01, rel=0.01)  # undamped: the amplitude holds


def test_spring_and_kinetic_energy_are_conserved_without_damping(tmp_path: Path) -> None:
    # the open circuit's drive follows the back-EMF sampled at each step's start, so a little current
    # (and a little damping) is left: a torque constant of 1e-12 N m/A takes the motor out entirely
    k = 1.5
    cfg, tr = _ringing(tmp_path, "elevation", k, extra="    motor.elevation.torque_constant: 1.0e-12\n")
    a, b = PlantParams.from_flat(cfg.plant).body_inertias()
    zero = np.zeros(3)
    energy = []
    for (eta, eps), (eta_d, eps_d) in zip(tr.joint_position, tr.joint_velocity, strict=True):
        wb, wa = body_rates(eta, eps, eta_d, eps_d, zero)
        energy.append(kinetic_energy(a, b, wa, wb) + 0.5 * k * (eps - 0.02) ** 2)
    energy = np.array(energy)
    assert energy[0] == pytest.approx(0.5 * k * 0.01**2)
    assert np.max(np.abs(energy - energy[0])) <= 1e-8 * energy[0], (
        np.max
    )  # measured 1.4e-9(np.abs(energy - energy[0]))


def test_damping_decays_at_c_over_2j(tmp_path: Path) -> None:
    k, c = 2.0, 0.004
    cfg, tr = _ringing(tmp_path, "elevation", k, c)
    j = PlantParams.from_flat(cfg.plant).body_inertias()[0][1, 1]
    q = tr.joint_position[:, 1] - 0.02
    late = tr.t > 2.0
    envelope = np.max(np.abs(q[late]))
    assert envelope == pytest.approx(
        0.01 * math.exp(-c / (2 * j) * tr.t[late][np.argmax(np.abs(q[late]))]), rel=0.02
    )


@pytest.mark.parametrize(
    ("body", "words"),
    [
        ("cable.elevation.stiffness: -1.0", "cable.elevation.stiffness: must be >= 0"),
        ("cable.azimuth.damping: fast", "cable.azimuth.damping: must be a number"),
        ("cable.elevation.neutral: 90.0", "cable.elevation.neutral: is an angle in rad"),
        ("cable.elevation.stifness: 1.0", "did you mean 'cable.elevation.stiffness'"),
    ],
)
def test_bad_cable_parameters_are_one_line_each(tmp_path: Path, body: str, words: str) -> None:
    assert_plant_override_refused(tmp_path, body, words)


def test_cable_too_stiff_for_the_substep_is_refused() -> None:
    from gimbal_plant.plant import check_stop_stability

    p = PlantParams.from_flat({"cable.elevation.stiffness": 1.0e5})
    with pytest.raises(ParameterError, match=r"cable.elevation: cable restraint too stiff"):
        check_stop_stability(p, 0.001)


def test_cable_off_is_the_default_and_a_neutral_alone_changes_nothing() -> None:
    assert PlantParams().cable_elevation.stiffness == 0.0 == PlantParams().cable_azimuth.damping
    path = REPO / "scenarios/test2_a2.yaml"
    a = from_scenario(load_scenario(path), "cascade")
    b = from_scenario(load_scenario(path, [parse_assignment("plant.cable.elevation.neutral=0.3")]), "cascade")
    assert b.plant["cable.elevation.neutral"] == 0.3
    a.duration = b.duration = 0.5
    ta, tb = run_engine(a, compiled=True), run_engine(b, compiled=True)
    for name, x in ta.arrays().items():
        assert np.array_equal(x.view(np.int64), tb.arrays()[name].view(np.int64)), name
