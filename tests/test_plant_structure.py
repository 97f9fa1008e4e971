"""The structural mode (plant.structure.<axis>: a two-inertia model, the payload on a torsional shaft
from the motor's rotor): its frequency response measured through the engine puts the resonance and
the anti-resonance where the analytic transfer function does; without damping or torque the plant
conserves energy (a still base) and its Jacobi integral (a base turning at a constant rate, which
exercises the rotors' carrier rates and the elevation rotor's reaction about k); it is validated
like every plant parameter; and off it changes nothing."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from gimbal_plant.base import BaseSample
from gimbal_plant.dynamics import body_rates, kinetic_energy
from gimbal_plant.params import ParameterError, PlantParams
from gimbal_plant.plant import GimbalPlant, check_stop_stability
from plant_helpers import assert_plant_override_refused
from scipy import signal

from gimbal_ws.analysis.frequency_response import excitation
from gimbal_ws.engine.run import run_engine
from gimbal_ws.rundata.runconfig import from_scenario
from gimbal_ws.scenario.loader import load_scenario
from gimbal_ws.scenario.settings import parse_assignment

REPO = Path(__file__).resolve().parents[1]


def _ring_down(path: Path, duration: float = 24.0):
    """The elevation's mode at 80 Hz (zeta 0.02), its motor out (a torque constant of 1e-12 N m/A: no
    torque, no back-EMF damping), the payload driven by a white disturbance torque (20-200 Hz) at a
    4 kHz control rate; the engine's traces, the torque each step held and the run's config."""
    path.write_text(
        "version: 1\nname: structure_frf\n"
        f"duration: {duration} s\ncontrol_rate: 4000 Hz\nloop: traditional\n"
        "commands:\n  elevation: {rate: 0 deg/s}\n  azimuth: {rate: 0 deg/s}\n"
        "disturbance_torque:\n  elevation:\n    psd:\n      unit: (N m)^2/Hz\n"
        "      points: [[20, 1.0e-6], [200, 1.0e-6]]\n      seed: 3\n      resolution: 0.05 Hz\n"
        "overrides:\n  plant:\n"
        "    structure.elevation: {frequency: 80 Hz, damping_ratio: 0.02}\n"
        "    motor.elevation.torque_constant: 1.0e-12\n"
        "    inner.cg_offset: 0.0\n"
    )
    config = from_scenario(load_scenario(path), "traditional")
    traces = run_engine(config, compiled=True)
    return traces, excitation(traces, config, "torque.elevation"), config


def _h1(u: np.ndarray, y: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """The H1 estimate of the frequency response y/u (Welch, Hann, 0.24 Hz resolution)."""
    f, puu = signal.welch(u, fs, nperseg=16384)
    _, puy = signal.csd(u, y, fs, nperseg=16384)
    return f, puy / puu


def _extremum(f: np.ndarray, mag: np.ndarray, lo: float, hi: float, sign: float) -> float:
    """The frequency of the largest (sign 1) or smallest (sign -1) |H| in [lo, hi], refined by a
    parabola through the three bins around it (in dB)."""
    band = np.flatnonzero((f >= lo) & (f <= hi))
    db = sign * 20.0 * np.log10(mag[band])
    i = int(np.argmax(db))
    y0, y1, y2 = db[i - 1], db[i], db[i + 1]
    return float(f[band[i]] + 0.5 * (y0 - y2) / (y0 - 2.0 * y1 + y2) * (f[1] - f[0]))


def test_resonance_and_anti_resonance_where_the_two_inertia_model_puts_them(tmp_path: Path) -> None:
    traces, u, config = _ring_down(tmp_path / "frf.yaml")
    p = PlantParams.from_flat(config.plant)
    (_, _), (k, c) = p.shafts()
    j_m, j_l = p.motor_elevation.rotor_inertia, p.payload_inertia(1)
    # the analytic transfer functions, torque on the payload -> payload rate and -> rotor rate:
    #   w_L/T = (J_m s^2 + c s + k) / (s D),  w_m/T = (c s + k) / (s D),
    #   D = J_m J_L s^2 + c (J_m + J_L) s + k (J_m + J_L)
    grid = np.linspace(40.0, 120.0, 80001)
    s = 2j * math.pi * grid
    d = s * (j_m * j_l * s**2 + c * (j_m + j_l) * s + k * (j_m + j_l))
    analytic_anti = float(grid[np.argmin(np.abs((j_m * s**2 + c * s + k) / d))])
    analytic_res = float(grid[np.argmax(np.abs((c * s + k) / d))])
    assert analytic_res == pytest.approx(80.0, rel=1e-3)  # frequency: the free-free resonance
    # the zeros at sqrt(k / J_m) (the rotor as an absorber), the minimum of |H| pulled 0.4 % below
    # them by the resonance 8 % above
    assert analytic_anti == pytest.approx(math.sqrt(k / j_m) / (2 * math.pi), rel=0.005)
    fs = 1.0 / config.dt
    skip = int(1.0 * fs)  # the first second: the mode's transient
    f, h_load = _h1(u[skip:], traces.los_rate[skip:, 1], fs)
    _, h_motor = _h1(u[skip:], traces.motor_velocity[skip:, 1], fs)
    resonance = _extremum(f, np.abs(h_motor), 60.0, 100.0, 1.0)
    anti = _extremum(f, np.abs(h_load), 60.0, analytic_res - 2.0, -1.0)
    assert resonance == pytest.approx(analytic_res, rel=0.01), (resonance, analytic_res)  # measured -0.01 %
    assert anti == pytest.approx(analytic_anti, rel=0.01), (anti, analytic_anti)  # measured -0.17 %


def _jacobi(p: PlantParams, w_p: np.ndarray):
    """h(q, q_d) = sum q_d dL/dq_d - L of the two-inertia gimbal, q = (eta, eps, r_az, r_el), from its
    Lagrangian L = T - V written independently of the plant's equations: T the gimbals' kinetic energy
    (eqs 6-8, the payload's inertias) plus each rotor's about its axis, 1/2 J_m (w_pk + r_az_d)^2 and
    1/2 J_m (w_Be + r_el_d)^2; V the shafts' springs. dL/dq_d by central differences (T is quadratic
    in q_d: exact but for rounding). Conserved when the base turns at a constant rate (L does not
    depend on t), the energy T + V on a still base."""
    a, b = p.body_inertias()
    (k_az, _), (k_el, _) = p.shafts()
    jma, jme = p.motor_azimuth.rotor_inertia, p.motor_elevation.rotor_inertia

    def kinetic(q: np.ndarray, qd: np.ndarray) -> float:
        wb, wa = body_rates(q[0], q[1], qd[0], qd[1], w_p)
        return (
            kinetic_energy(a, b, wa, wb)
            + 0.5 * jma * (w_p[2] + qd[2]) ** 2
            + 0.5 * jme * (wb[1] + qd[3]) ** 2
        )

    def h(q: np.ndarray, qd: np.ndarray) -> float:
        momenta = []
        for i in range(4):
            step = np.zeros(4)
            step[i] = 1e-3 * (1.0 + abs(qd[i]))
            momenta.append((kinetic(q, qd + step) - kinetic(q, qd - step)) / (2.0 * step[i]))
        spring = 0.5 * k_az * (q[2] - q[0]) ** 2 + 0.5 * k_el * (q[3] - q[1]) ** 2
        return float(np.dot(qd, momenta)) - kinetic(q, qd) + spring

    return h


@pytest.mark.parametrize("w_p", [(0.0, 0.0, 0.0), (0.3, -0.2, 0.5)], ids=["still", "turning"])
def test_energy_and_jacobi_integral_conserved_without_damping_or_torque(w_p) -> None:
    p = PlantParams.from_flat({
        "structure.elevation.frequency": 60.0, "structure.azimuth.frequency": 45.0,
        "motor.elevation.torque_constant": 1e-12, "motor.azimuth.torque_constant": 1e-12,
        "integrator.substeps": 16, "limits.elevation.travel": 0.0,
        "initial.elevation": 0.4, "initial.elevation_rate": 0.3, "initial.azimuth_rate": -0.2,
    })  # fmt: skip
    plant = GimbalPlant(p)
    x = plant.state  # the shafts twisted: both rotors off their payloads
    plant.state = x._replace(
        rotor_el=x.rotor_el + 0.01, rotor_az=x.rotor_az - 0.008, rotor_el_d=x.rotor_el_d + 0.5
    )
    h = _jacobi(p, np.array(w_p))
    base = BaseSample(omega=w_p)
    values = []
    for _ in range(2000):
        x = plant.state
        values.append(h(np.array([x.eta, x.eps, x.rotor_az, x.rotor_el]),
                        np.array([x.eta_d, x.eps_d, x.rotor_az_d, x.rotor_el_d])))  # fmt: skip
        plant.step(0.0, 0.0, base, 1e-3, base_next=base)
    drift = np.max(np.abs(np.array(values) - values[0])) / abs(values[0])
    # measured 5.6e-8 (still) and 6.5e-8 (turning) over 2 s; RK4's error (x32 at half the substeps);
    # without the elevation rotor's reaction about k the turning case drifts 5.8e-3
    assert drift < 3e-7, drift


def test_stiff_shafts_approach_the_rigid_plant() -> None:
    """Shafts of 4e3 and 4e4 N m/rad (modes near 260 and 840 Hz, damped): under a step of voltage on a
    turning base the two-inertia plant follows the rigid plant (the rotors on their payloads) to 2e-5
    rad/s and 2e-6 rad/s after 0.3 s: the difference falls as 1/k."""
    base = BaseSample(omega=(0.05, 0.1, -0.05))
    out = []
    for k, c in ((0.0, 0.0), (4.0e3, 0.5), (4.0e4, 1.5)):
        axes = ("elevation", "azimuth")
        flat = {f"structure.{j}.{n}": v for j in axes for n, v in (("stiffness", k), ("damping", c))}
        plant = GimbalPlant(PlantParams.from_flat({**flat, "integrator.substeps": 60}))
        for _ in range(300):
            plant.step(5.0, -5.0, base, 1e-3, base_next=base)
        out.append(np.array(plant.state[:4]))
    soft, stiff = (float(np.max(np.abs(x - out[0]))) for x in out[1:])
    assert stiff < 3e-5 and soft / stiff == pytest.approx(10.0, rel=0.1), (soft, stiff)  # 1.36e-4, 1.36e-5


@pytest.mark.parametrize(
    ("body", "words"),
    [
        ("structure.elevation: {stiffness: -1.0}", "structure.elevation.stiffness: must be >= 0"),
        ("structure.elevation: {frequency: 80 Hz, damping_ratio: 1.5}",
         "structure.elevation.damping_ratio: must be in [0, 1)"),
        ("structure.elevation: {frequency: 80}", "missing unit: expected a frequency with a unit (Hz)"),
        ("structure.azimuth: {frequency: 80 deg}", "wrong unit 'deg'"),
        ("structure.azimuth: {frequency: 80 Hz, stiffness: 300.0}", "not both"),
        ("structure.elevation: {damping_ratio: 0.1}", "damping_ratio: needs a frequency"),
        ("structure.elevation.frequncy: 80 Hz", "did you mean 'structure.elevation.frequency'"),
    ],
)  # fmt: skip
def test_bad_structure_parameters_are_one_line_each(tmp_path: Path, body: str, words: str) -> None:
    assert_plant_override_refused(tmp_path, body, words)


def test_bad_structure_parameter_exits_2_with_one_line(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(
        "version: 1\nname: bad\nduration: 1 s\noverrides:\n  plant:\n    structure.elevation.frequency: 80\n"
    )
    cli = [sys.executable, "-m", "gimbal_ws.cli", "validate", str(path)]
    done = subprocess.run(cli, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done
    lines = [x for x in done.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and "bad.yaml:6" in lines[0] and "missing unit" in lines[0], done.stderr


def test_a_study_varies_the_frequency_with_its_unit(tmp_path: Path, capsys) -> None:
    from gimbal_ws.cli import main

    study = tmp_path / "modes.yaml"
    body = (
        f"version: 1\nname: modes\nscenario: {REPO / 'scenarios/sight_tracked_vehicle.yaml'}\nseed: 7\n"
        "set:\n  duration: 0.2 s\ngrid:\n  plant.structure.elevation.frequency: [{a}, {b}]\n"
    )
    study.write_text(body.format(a="60 Hz", b="100 Hz"))
    assert main(["study", str(study), "--workers", "1", "--out", str(tmp_path / "out"), "--no-progress"]) == 0
    rows = (tmp_path / "out" / "results.csv").read_text().splitlines()
    assert len(rows) == 3 and all(",ok" in r for r in rows[1:])
    study.write_text(body.format(a="60", b="100"))  # bare numbers: refused at the grid's line
    assert main(["study", str(study), "--workers", "1", "--out", str(tmp_path / "bad"), "--no-progress"]) == 2
    assert "modes.yaml:8: plant.structure.elevation.frequency: missing unit" in capsys.readouterr().err


def test_a_mode_too_fast_for_the_substep_is_refused() -> None:
    p = PlantParams.from_flat({"structure.elevation.frequency": 80.0})  # 1 substep at 1 kHz
    with pytest.raises(
        ParameterError,
        match=r"structure.elevation: two-inertia plant .* too fast .* set integrator.substeps >= 2",
    ):
        check_stop_stability(p, 0.001)
    check_stop_stability(
        PlantParams.from_flat({"structure.elevation.frequency": 80.0, "integrator.substeps": 2}), 5e-4
    )


def test_structure_off_is_the_default_and_changes_nothing() -> None:
    assert not PlantParams().flexible
    assert PlantParams().body_inertias()[0][1, 1] == pytest.approx(0.0098 + 0.0017)
    path = REPO / "scenarios/test2_a2.yaml"
    a = from_scenario(load_scenario(path), "cascade")
    b = from_scenario(
        load_scenario(path, [parse_assignment("plant.structure.azimuth.frequency=0 Hz")]), "cascade"
    )
    a.duration = b.duration = 0.5
    ta, tb = run_engine(a, compiled=True), run_engine(b, compiled=True)
    for name, x in ta.arrays().items():
        assert np.array_equal(x.view(np.int64), tb.arrays()[name].view(np.int64)), name
    assert np.isnan(ta.motor_velocity).all()  # no motor side without a mode
