"""Transport delays (docs/model.md#transport-delays): the delay line, each holder shifting its signal
by exactly n samples, an engine recording whose delayed signals are their undelayed models shifted by
n, the phase a delay of n samples costs (omega n T, measured through the engine against the same run
without it), the linear model's, the scenario's field (one line, exit 2, per mistake) and the budget's
sources."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from delays_on import DELAYS_ON
from gimbal_control.controller import GimbalController
from gimbal_control.inputs import outer_axis_rate
from gimbal_control.params import ControllerParams
from gimbal_plant.base import BaseSample
from gimbal_plant.params import PlantParams
from gimbal_plant.plant import GimbalPlant
from gimbal_sensors.gyro import RateGyro
from gimbal_sensors.params import AxisDelays, GyroParams, JointDelays, PickoffParams
from gimbal_sensors.pickoff import RatePickoff

from gimbal_common import delay_line
from gimbal_ws.analysis import frequency_response as fr
from gimbal_ws.analysis import linear
from gimbal_ws.cli import main
from gimbal_ws.engine.run import run_engine
from gimbal_ws.rundata.load import load_traces
from gimbal_ws.rundata.runconfig import from_scenario
from gimbal_ws.rundata.traces import RunTraces
from gimbal_ws.scenario.loader import load_scenario
from gimbal_ws.study import budget as bd

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "scenarios" / "test2_a2.yaml"
HEAD = "version: 1\nname: {name}\nduration: 1 s\nloop: cascade\ncontrol_rate: 1000 Hz\n"


def _shifted(x: np.ndarray, n: int, first: np.ndarray) -> np.ndarray:
    """x delayed by n rows, the rows before the first held at ``first``."""
    return np.concatenate([np.tile(first, (n, 1)), x[: len(x) - n]]) if n else x


# --- the delay line and the holders --------------------------------------------------------------


def test_a_line_returns_what_was_pushed_n_samples_before() -> None:
    line = delay_line.new_lines((0, 3, 1))
    delay_line.fill3(line, -1.0, -2.0, -3.0)
    out = [delay_line.delay3(line, float(j), 10.0 * j, 100.0 * j) for j in range(6)]
    assert [o[0] for o in out] == [0, 1, 2, 3, 4, 5]  # no delay: the value itself
    assert [o[1] for o in out] == [-2, -2, -2, 0, 10, 20]  # three samples, filled before the first
    assert [o[2] for o in out] == [-3, 0, 100, 200, 300, 400]
    assert delay_line.new_lines((0, 0)) == [0.0, 0.0]  # an undelayed axis is one float


def test_the_gyro_shifts_its_noisy_output_by_its_delay_per_axis() -> None:
    noisy = {"arw_deg_per_sqrt_h": 0.5, "quantization_dps": 0.001}
    plain = RateGyro(GyroParams.from_flat(noisy), 1e-3, seed=4)
    late = RateGyro(GyroParams.from_flat({**noisy, "delay_samples.e": 2, "delay_samples.d": 5}), 1e-3, seed=4)
    rates = np.random.default_rng(1).normal(size=(60, 3))
    y0 = plain.initial_output(rates[0])
    assert late.initial_output(rates[0]) == y0
    a = np.array([plain.step(r) for r in rates])
    b = np.array([late.step(r) for r in rates])
    assert np.array_equal(b[:, 0], a[:, 0])
    for axis, n in ((1, 2), (2, 5)):  # sample j + 1 is the undelayed sample j + 1 - n, y_0 before
        full = np.concatenate([[y0[axis]], a[:, axis]])
        assert np.array_equal(b[:, axis], np.concatenate([[y0[axis]] * n, full[1 : len(full) - n]]))


def test_the_pickoff_and_the_drive_shift_theirs() -> None:
    rng = np.random.default_rng(2)
    pick = RatePickoff(PickoffParams(delay_samples=JointDelays(azimuth=1, elevation=3)))
    plain = RatePickoff(PickoffParams())
    rates = rng.normal(size=(20, 4))
    a = np.array([plain.measure(*r) for r in rates])
    b = np.array([pick.measure(*r) for r in rates])
    assert np.array_equal(b[:, 0], _shifted(a[:, :1], 1, a[0, :1])[:, 0])
    assert np.array_equal(b[:, 1], _shifted(a[:, 1:], 3, a[0, 1:])[:, 0])
    late = GimbalPlant(PlantParams.from_flat({"motor.elevation.voltage_delay_samples": 2}))
    now, base = GimbalPlant(), BaseSample.still()
    volts = rng.uniform(-10, 10, size=(30, 2))
    for k in range(30):  # the late drive applies the command of two steps before, 0 V before the first
        late.step(volts[k, 0], volts[k, 1], base, 1e-3)
        now.step(volts[k, 0], volts[k - 2, 1] if k >= 2 else 0.0, base, 1e-3)
        assert late.state == now.state, k


# --- a recording's delayed signals --------------------------------------------------------------


def assert_gyro_shifted(tr: RunTraces, gyro: dict | None = None) -> None:
    """The recorded gyro is the undelayed gyro model (the run's gyro parameters, its delays
    ``DELAYS_ON["gyro"]`` off) on the recorded true rate, shifted per axis by exactly its delay."""
    delays = gyro or DELAYS_ON["gyro"]
    model = RateGyro(GyroParams(), tr.t[1] - tr.t[0])
    first = np.array(model.initial_output(tuple(tr.los_rate[0])))
    undelayed = np.array([first] + [model.step(tuple(w)) for w in tr.los_rate[:-1]])
    for i, axis in enumerate("red"):
        n = delays[f"delay_samples.{axis}"]
        assert np.array_equal(tr.gyro[:, i], _shifted(undelayed[:, i : i + 1], n, first[i : i + 1])[:, 0]), (
            axis
        )


def _delayed_config(loop: str, duration: float = 0.3):
    config = from_scenario(load_scenario(SCENARIO), loop)
    config.duration = duration
    for section, settings in DELAYS_ON.items():
        setattr(config, section, {**getattr(config, section), **settings})
    return config


@pytest.mark.parametrize("loop", ["cascade", "traditional"])
def test_a_recordings_delayed_signals_are_shifted_by_exactly_n(tmp_path: Path, loop: str) -> None:
    config = _delayed_config(loop)
    tr = load_traces(_record(config, tmp_path / "run.mcap"))
    assert_gyro_shifted(tr)
    n_steps, dt = tr.n_steps, config.dt
    base = [BaseSample(tuple(w), tuple(wd), tuple(a)) for w, wd, a in
            zip(tr.base_omega, tr.base_omega_dot, tr.base_linear_accel, strict=True)]  # fmt: skip
    # the drive: an undelayed plant given the recorded commands shifted by their delays
    plant_p, _, ctl_ps = config.core_objects()
    plant = GimbalPlant(PlantParams.from_flat({**config.plant, **dict.fromkeys(DELAYS_ON["plant"], 0)}))
    shift = {j: DELAYS_ON["plant"][f"motor.{j}.voltage_delay_samples"] for j in ("azimuth", "elevation")}
    v = tr.voltage  # (azimuth, elevation)
    for k in range(n_steps - 1):
        applied = [
            v[k - shift[j], c] if k >= shift[j] else 0.0 for c, j in enumerate(("azimuth", "elevation"))
        ]
        plant.step(applied[0], applied[1], base[k], dt, base_next=base[k + 1])
        assert (plant.state.eta, plant.state.eps) == tuple(tr.joint_position[k + 1]), k
        assert (plant.state.i_az, plant.state.i_el) == tuple(tr.motor_current[k + 1]), k
    if loop != "cascade":
        return
    # the pick-off: an undelayed controller given the pick-off of the recorded states shifted by its delays
    ctl = GimbalController(
        ControllerParams.from_flat({**config.controller, **dict.fromkeys(DELAYS_ON["controller"], 0)}), dt
    )
    picks = np.array(
        [
            (outer_axis_rate(q[1], w[0], w[2]), w[1])
            for q, w in zip(tr.joint_position, tr.los_rate, strict=True)
        ]
    )
    lag = [DELAYS_ON["controller"][f"pickoff_delay_samples.{j}"] for j in ("azimuth", "elevation")]
    for k in range(n_steps):
        p_az, p_el = (picks[max(0, k - n), c] for c, n in enumerate(lag))
        cmd = tr.cmd_los_rate[k]
        v_az, v_el = ctl.step(cmd[0], cmd[1], math.nan, math.nan, tr.gyro[k], p_az, p_el, math.nan, math.nan)
        assert (v_az, v_el) == tuple(tr.voltage[k]), k
    assert plant_p.motor_elevation.voltage_delay_samples == 1 and ctl_ps[0].pickoff_delay_samples.azimuth == 1


def _record(config, path: Path) -> Path:
    run_engine(config, record=path)
    return path


# --- the phase a delay costs --------------------------------------------------------------------

FREQS = (2.0, 10.0, 50.0)
# (delays, extra scenario lines, excited input, the delayed signal's input and output in the traces)
PHASE_CASES = {
    "gyro, 2 samples": ("delays: {gyro: 2 ms}\n", "", "cmd.elevation", 2,
                        lambda tr: tr.los_rate[:, 1], lambda tr: tr.gyro[:, 1]),
    "pick-off, 1 sample": ("delays: {pickoff: {elevation: 1 sample}}\n",
                           "overrides: {controller: {elevation.outer: {kp: 0.0, ki: 0.0}}}\n",
                           "torque.elevation", 1, lambda tr: tr.los_rate[:, 1], lambda tr: tr.voltage[:, 1]),
    "drive, 1 sample": ("delays: {voltage: {elevation: 1 ms}}\n", "", "cmd.elevation", 1,
                         lambda tr: tr.voltage[:, 1], lambda tr: tr.motor_current[:, 1]),
}  # fmt: skip


def _response(path: Path, inp: str, freq: float, x_of, y_of) -> complex:
    """Y/X at ``freq`` (the cross-spectrum over the auto-spectrum at its bin, after the settling) of
    the engine's run of ``path`` excited at ``inp``."""
    base = load_scenario(path)
    settle, seg, n = fr.plan(freq, base.dt)
    config = from_scenario(
        load_scenario(
            path,
            settings=fr.excitation_settings(
                inp, freq, fr.DEFAULT_AMPLITUDE[inp.partition(".")[0]], n * base.dt
            ),
        ),
        "cascade",
    )
    tr = run_engine(config)
    x, y = x_of(tr)[settle:], y_of(tr)[settle:]
    k = int(np.argmin(np.abs(np.fft.rfftfreq(seg, base.dt) - freq)))
    fx = np.fft.rfft(x[: len(x) // seg * seg].reshape(-1, seg), axis=1)[:, k]
    fy = np.fft.rfft(y[: len(y) // seg * seg].reshape(-1, seg), axis=1)[:, k]
    return complex(np.mean(np.conj(fx) * fy) / np.mean(np.abs(fx) ** 2))


@pytest.mark.parametrize("case", list(PHASE_CASES))
def test_a_delay_of_n_samples_costs_omega_n_t_of_phase(tmp_path: Path, case: str) -> None:
    delays, extra, inp, n, x_of, y_of = PHASE_CASES[case]
    late, plain = tmp_path / "late.yaml", tmp_path / "plain.yaml"
    plain.write_text(HEAD.format(name="plain") + extra)
    late.write_text(HEAD.format(name="late") + extra + delays)
    for freq in FREQS:
        cost = np.angle(_response(late, inp, freq, x_of, y_of) / _response(plain, inp, freq, x_of, y_of))
        expected = -2 * math.pi * freq * n * 1e-3
        print(case, freq, math.degrees(cost), math.degrees(expected))
        assert abs(cost - expected) < math.radians(0.01), (freq, math.degrees(cost), math.degrees(expected))


def test_the_linear_loops_carry_the_delays() -> None:
    """A gyro delay of n samples lowers the outer loop's phase margin by omega_c n T (its gain, so its
    crossover, unchanged); the discrete loop with every delay off is exactly the one without them."""
    plain = linear.default_model()
    late = linear.default_model(gyro=GyroParams(delay_samples=AxisDelays(e=2, d=2)))
    for ch in ("elevation", "azimuth"):
        for discrete in (True, False):
            a = linear.loop_margins(ch, "cascade", plain, discrete)["outer"]
            b = linear.loop_margins(ch, "cascade", late, discrete)["outer"]
            wc = a["gain_crossover_rad_s"]
            assert abs(b["gain_crossover_rad_s"] - wc) < 1e-6 * wc
            assert abs((a["phase_margin_deg"] - b["phase_margin_deg"]) - math.degrees(wc * 2e-3)) < 1e-3
    assert linear.has_delays(late) and not linear.has_delays(linear.without_delays(late))
    r0 = linear.closed_loop_rate_response("elevation", "cascade", model=plain, discrete=True)
    r1 = linear.closed_loop_rate_response(
        "elevation", "cascade", model=linear.without_delays(late), discrete=True
    )
    assert np.array_equal(r0.num[0][0], r1.num[0][0]) and np.array_equal(r0.den[0][0], r1.den[0][0])


def test_freqresp_predicts_the_measured_response_with_delays(tmp_path: Path) -> None:
    path = tmp_path / "late.yaml"
    path.write_text(HEAD.format(name="late") + "delays: {gyro: 2 ms, pickoff: 1 sample}\n")
    points, lin, _ = fr.run_freqresp(path, "cmd.elevation", "elevation", [2.0, 10.0], None, "cascade")
    assert lin is not None and lin.undelayed is not None
    for p in points:
        assert abs(p.gain_db - p.linear_gain_db) < 0.01 and abs(p.phase_deg - p.linear_phase_deg) < 0.1, p


# --- the scenario's field, the nodes' parameters, the budget ------------------------------------


@pytest.mark.parametrize(
    ("delays", "words"),
    [
        ("{gyro: 2.5 ms}", "delays.gyro: 2.5 ms is not a whole number of samples at 1000 Hz (1 ms a sample):"
         " the nearest are 2 samples (2 ms) and 3 (3 ms)"),
        ("{voltage: {azimuth: 1.5 samples}}", "delays.voltage: azimuth: 1.5 samples is not a whole number"),
        ("{pickoff: 2}", "delays.pickoff: missing unit: expected a delay: a time (s, ms, us) or a number of"
         " samples"),
        ("{gyro: -1 ms}", "delays.gyro: must be >= 0 (a delay)"),
        ("{gyro: {x: 1 ms}}", "delays.gyro: unknown axis 'x': expected r, e, d"),
        ("{voltage: 2 V}", "delays.voltage: wrong unit 'V'"),
    ],
)  # fmt: skip
def test_a_bad_delay_is_one_line_exit_2(tmp_path: Path, capsys, delays: str, words: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(HEAD.format(name="bad") + f"delays: {delays}\n")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{path}:6: {words}" in err[0], err


def test_a_delay_given_twice_is_refused_and_one_given_once_sets_the_nodes(tmp_path: Path, capsys) -> None:
    path = tmp_path / "twice.yaml"
    path.write_text(
        HEAD.format(name="twice") + "delays: {gyro: 2 ms}\noverrides: {gyro: {delay_samples.e: 1}}\n"
    )
    assert main(["validate", str(path)]) == 2
    assert "overrides.gyro.delay_samples.e sets this delay too" in capsys.readouterr().err
    path.write_text(
        HEAD.format(name="once") + "delays: {gyro: {e: 2 ms}, pickoff: 1 sample, voltage: 3 samples}\n"
    )
    config = from_scenario(load_scenario(path, settings=None), "cascade")
    nodes = config.node_parameters()
    assert (nodes["gyro"]["delay_samples.r"], nodes["gyro"]["delay_samples.e"]) == (0, 2)
    assert nodes["controller"]["pickoff_delay_samples.azimuth"] == 1
    assert nodes["plant"]["motor.elevation.voltage_delay_samples"] == 3
    # at 500 Hz 2 ms is one sample
    fast = load_scenario(path, settings=[_setting("control_rate", "500 Hz")])
    assert fast.delays["gyro"] == {"delay_samples.e": 1}


def _setting(key: str, value: str):
    from gimbal_ws.scenario.settings import Setting

    return Setting(key, value, "--set")


def test_the_delays_are_budget_sources_where_the_scenario_sets_them(tmp_path: Path) -> None:
    path = tmp_path / "b.yaml"
    body = "base: {angular_rate: {j: {sinusoid: {amplitude: 2 deg/s, frequency: 3 Hz}}}}\n"
    path.write_text(HEAD.format(name="b") + body + "delays: {gyro: 2 ms, voltage: {azimuth: 1 ms}}\n")
    by = {s.name: s for s in bd.error_sources(load_scenario(path))}
    assert "pickoff_delay" not in by and by["gyro_delay"].via == "base_angular_vibration"
    assert dict(by["voltage_delay"].off) == {
        "delays.voltage": None,
        "plant.motor.azimuth.voltage_delay_samples": 0,
    }
    # its off settings switch it off
    off = load_scenario(path, settings=[_setting(k, v) for k, v in by["gyro_delay"].off])
    assert not bd.delay_sources(off, None)[0].name.startswith("gyro")
    path.write_text(HEAD.format(name="b") + body)
    assert not [s for s in bd.error_sources(load_scenario(path)) if s.name.endswith("_delay")]
