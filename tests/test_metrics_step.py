"""Metrics against analytic first- and second-order step responses, and on RunTraces."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gimbal_ws.analysis.metrics import compute_metrics, error_metrics, step_metrics, to_jsonable
from gimbal_ws.rundata.traces import RunTraces

DT = 1e-3


def second_order(t: np.ndarray, zeta: float, wn: float) -> np.ndarray:
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    return 1 - np.exp(-zeta * wn * t) * np.sin(wd * t + phi) / math.sqrt(1 - zeta**2)


@pytest.mark.parametrize("tau", [0.05, 0.2])
def test_first_order(tau: float) -> None:
    t = np.arange(0, 3.0 + DT / 2, DT)
    y = 10.0 * (1 - np.exp(-t / tau))
    m = step_metrics(t, y, 10.0)
    assert m["overshoot_pct"] == 0.0
    assert m["rise_time_s"] == pytest.approx(tau * math.log(9.0), abs=DT)
    assert m["settling_time_s"] == pytest.approx(-tau * math.log(0.02), abs=DT)


@pytest.mark.parametrize(("zeta", "wn"), [(0.3, 20.0), (0.5, 14.0), (0.7, 50.0)])
def test_second_order(zeta: float, wn: float) -> None:
    t = np.arange(0, 3.0 + DT / 2, DT)
    y = 10.0 * second_order(t, zeta, wn)
    m = step_metrics(t, y, 10.0)
    assert m["overshoot_pct"] == pytest.approx(
        100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), abs=0.05
    )
    # Reference times from a 100x finer grid (root of the analytic response).
    tf = np.arange(0, 3.0, DT / 100)
    yf = second_order(tf, zeta, wn)
    t10, t90 = tf[np.argmax(yf >= 0.1)], tf[np.argmax(yf >= 0.9)]
    assert m["rise_time_s"] == pytest.approx(t90 - t10, abs=DT)
    ts = tf[np.nonzero(np.abs(yf - 1) > 0.02)[0][-1]]
    assert m["settling_time_s"] == pytest.approx(ts, abs=DT)


def test_downward_step_and_undershoot() -> None:
    t = np.arange(0, 2.0, DT)
    y = 10.0 + 5.0 * np.exp(-t / 0.1)  # starts at 15, settles to 10 from above: no overshoot
    m = step_metrics(t, y, 10.0)
    assert m["overshoot_pct"] == 0.0
    assert m["rise_time_s"] == pytest.approx(0.1 * math.log(9.0), abs=DT)
    assert m["settling_time_s"] == pytest.approx(0.1 * math.log(5.0 / 0.2), abs=DT)


def test_never_settled_and_never_risen_are_nan() -> None:
    t = np.arange(0, 1.0, DT)
    m = step_metrics(t, 8.0 * (1 - np.exp(-t / 0.05)), 10.0)  # stalls at 80 %
    assert math.isnan(m["rise_time_s"]) and math.isnan(m["settling_time_s"]) and m["overshoot_pct"] == 0.0
    z = step_metrics(t, np.sin(t), 0.0)
    assert all(math.isnan(v) for v in z.values())


def test_error_metrics() -> None:
    t = np.arange(0, 1.0 + DT / 2, DT)
    r = np.full_like(t, 10.0)
    y = np.where(t < 0.5, 0.0, 9.0)
    e = error_metrics(t, y, r, window=0.1)
    assert e["steady_state_error"] == pytest.approx(1.0)
    assert e["rms_error"] == pytest.approx(math.sqrt((500 * 100 + 501 * 1) / t.size))


def _traces(kind: str) -> RunTraces:
    t = np.arange(0, 2.0 + DT / 2, DT)
    tr = RunTraces.empty(t.size)
    tr.t = t
    cmd = math.radians(10.0)
    resp = cmd * second_order(t, 0.5, 14.0)
    if kind == "rate":
        tr.cmd_los_rate[:] = cmd
        tr.los_rate[:, 0] = 0.0
        tr.los_rate[:, 1] = resp
        tr.los_rate[:, 2] = cmd * (1 - np.exp(-t / 0.1))
    else:
        tr.cmd_los_angle[:] = cmd
        tr.los_angle[:, 0] = resp
        tr.los_angle[:, 1] = resp
    tr.voltage[:, 0] = 3.0 * np.sin(t)  # azimuth
    tr.voltage[:, 1] = -5.0 * np.exp(-t)  # elevation
    tr.motor_current[:, 0] = 0.2
    tr.motor_current[:, 1] = -0.5
    tr.disturbance_static[:, 1] = -0.3 * np.cos(t)
    tr.metadata = {
        "scenario": "s",
        "loop": "cascade",
        "mode": "stabilization" if kind == "rate" else "tracking",
    }
    return tr


def test_compute_metrics_rate_run() -> None:
    rows = compute_metrics(_traces("rate"))
    assert [r["channel"] for r in rows] == ["elevation", "azimuth"]
    el, az = rows
    assert (
        el["kind"] == "rate" and el["unit"] == "deg/s" and el["loop"] == "cascade" and el["scenario"] == "s"
    )
    assert el["overshoot_pct"] == pytest.approx(100 * math.exp(-0.5 * math.pi / math.sqrt(0.75)), abs=0.05)
    assert az["overshoot_pct"] == 0.0
    assert az["rise_time_s"] == pytest.approx(0.1 * math.log(9), abs=DT)
    assert abs(el["steady_state_error"]) < 1e-3
    assert el["peak_voltage_V"] == pytest.approx(5.0) and az["peak_voltage_V"] == pytest.approx(3.0, abs=1e-6)
    assert el["peak_current_A"] == 0.5 and az["peak_current_A"] == 0.2  # the recorded current, A
    assert el["peak_static_disturbance_Nm"] == pytest.approx(0.3) and az["peak_static_disturbance_Nm"] is None
    assert el["command_final"] == pytest.approx(10.0) and az["command_final"] == pytest.approx(10.0)


def test_compute_metrics_angle_run_without_current() -> None:
    """A tracking run (older recordings say ``mode: tracking``, newer ``kind: angle``); a recording
    without /gimbal/motor/current reports no peak current rather than one derived from the torque."""
    tr = _traces("angle")
    tr.motor_current[:] = np.nan
    el, az = compute_metrics(tr)
    assert el["kind"] == "angle" and el["unit"] == "deg"
    assert el["rise_time_s"] == pytest.approx(az["rise_time_s"])
    assert math.isnan(el["peak_current_A"])
    tr.metadata = {"kind": "angle", "scenario": "s", "loop": "cascade"}
    assert compute_metrics(tr)[0]["kind"] == "angle"


def test_zero_command_reports_rms_only() -> None:
    tr = _traces("rate")
    tr.cmd_los_rate[:] = 0.0
    tr.los_rate[:, 1] = math.radians(1.0) * np.sin(2 * np.pi * 2 * tr.t)
    el = compute_metrics(tr, channels=["elevation"])[0]
    assert math.isnan(el["overshoot_pct"]) and math.isnan(el["settling_time_s"])
    assert el["rms_error"] == pytest.approx(1 / math.sqrt(2), rel=1e-3)
    assert to_jsonable([el])[0]["overshoot_pct"] is None


def test_missing_seconds_count_gaps_of_recorded_topics_only() -> None:
    """A gyro silent for the whole run is gyro_lost_s = the run; a bag without /gimbal/gyro at all
    (a by-hand `gimbal-ws record` of two topics) knows nothing of it: NaN, as for the voltages."""
    tr = _traces("rate")
    tr.gyro[:] = np.nan
    tr.voltage[:100, 1] = np.nan
    every = ["/gimbal/joint_states", "/gimbal/motor/voltage", "/gimbal/gyro", "/gimbal/cmd/los_rate"]
    tr.metadata["source"] = {"path": "bag", "dt_ns": 1_000_000, "topics": every}
    el, az = compute_metrics(tr)
    assert el["gyro_lost_s"] == pytest.approx(tr.n_steps * DT) and el["no_command_s"] == pytest.approx(0.1)
    assert az["no_command_s"] == 0.0
    tr.metadata["source"]["topics"] = ["/gimbal/joint_states", "/gimbal/los_rate"]
    el, _ = compute_metrics(tr)
    assert math.isnan(el["gyro_lost_s"]) and math.isnan(el["no_command_s"])


def _with_gaps(rng: np.random.Generator, shape: tuple[int, ...], what: str) -> np.ndarray:
    """Random values with NaN, +-inf or whole NaN rows put in, per ``what``."""
    x = rng.normal(size=shape)
    if what == "nan":
        x[rng.random(shape) < 0.1] = np.nan
    elif what == "inf":
        x[rng.random(shape) < 0.05] = np.inf
        x[rng.random(shape) < 0.05] = -np.inf
    elif what == "nan rows":
        x[rng.random(shape[0]) < 0.2] = np.nan
    elif what == "all nan":
        x[:] = np.nan
    return x


@pytest.mark.parametrize("what", ["finite", "nan", "inf", "nan rows", "all nan", "empty"])
def test_peak_integral_and_gyro_lost_equal_their_definitions(what: str) -> None:
    """The fast routes (every value finite, no NaN at all) give the very numbers of the plain
    definitions: max |x| over the finite samples, the trapezoid of nan_to_num of the rate, the
    steps whose every gyro axis is NaN."""
    from gimbal_ws.analysis import metrics as m

    rng = np.random.default_rng(len(what))
    n = 0 if what == "empty" else 500
    x = _with_gaps(rng, (n, 2), what)[:, 1]  # a strided column, as traces hold them
    finite = np.isfinite(x)
    want = float(np.max(np.abs(x[finite]))) if finite.any() else math.nan
    assert np.array_equal(m._peak(x), want, equal_nan=True)
    t = np.arange(n) * DT
    r = np.nan_to_num(x)
    want_integral = np.zeros_like(r)
    want_integral[1:] = np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(t))
    assert m._integral(t, x).tobytes() == want_integral.tobytes()
    tr = RunTraces.empty(max(n, 1))
    tr.gyro[:] = _with_gaps(rng, tr.gyro.shape, what if what != "empty" else "finite")
    lost = int(np.isnan(tr.gyro).all(axis=1).sum()) * DT
    assert m.missing_seconds(tr, "elevation", DT)["gyro_lost_s"] == lost
