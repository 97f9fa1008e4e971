"""Frequency response of the nonlinear loop by stepped sines, beside the linear prediction.

For each frequency the scenario's parameters and operating point are kept, its base motion,
commands and disturbance torques replaced by one sine on the chosen input (base rate about i, j or
k; a LOS-rate command; an external disturbance torque on a joint, the scenario's
``disturbance_torque:``), run on the compiled engine, settled for ``settle_time`` (at least 1.5 s
and two periods), then measured over ``SEGMENTS`` segments of whole periods. The gain and phase
are the cross-spectrum over the input's auto-spectrum at the excitation frequency
(scipy.signal.csd / welch, rectangular window on whole periods, so the frequency sits exactly on a
bin), with the magnitude-squared coherence over the same segments (scipy.signal.coherence).
Output: the true inertial LOS rate of the channel (ω_Ae elevation, ω_Ad azimuth), so gains are
rad/s per rad/s (base and command inputs) or rad/s per N m (torque inputs). The linear prediction
is gimbal_ws.analysis.linear's discrete closed loop from the same parameters (the torque held over each
control step, as the plant holds it, is its ZOH input), evaluated in a forked process while this one
steps the engine (importing python-control, with SciPy's signal package and pyplot, took most of a
freqresp's time), at the measured frequencies and along the Bode plot's curve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from gimbal_common.names import CHANNELS

from gimbal_ws.common.errors import UserError

INPUTS = ("base.i", "base.j", "base.k", "cmd.elevation", "cmd.azimuth", "torque.elevation", "torque.azimuth")
HEADER = "freq_hz,gain_db,phase_deg,coherence,linear_gain_db,linear_phase_deg"
SEGMENTS = 4
MIN_SEGMENT_S = 0.5
DEG = math.pi / 180
# default excitation amplitude per input kind (SI): 1 deg/s of base rate or command; 0.01 N m of
# torque (at most ~5 deg/s of LOS rate, at the traditional loop's resonance near 2 Hz, under 1 V)
DEFAULT_AMPLITUDE = {"base": 1.0 * DEG, "cmd": 1.0 * DEG, "torque": 0.01}


def input_unit(inp: str) -> str:
    """The SI unit of the input ``inp`` (its amplitude's, the gain's denominator)."""
    return "N m" if inp.startswith("torque.") else "rad/s"


@dataclass
class Point:
    freq_hz: float
    gain_db: float
    phase_deg: float
    coherence: float
    linear_gain_db: float
    linear_phase_deg: float

    def csv(self) -> str:
        return ",".join(_num(v) for v in (self.freq_hz, self.gain_db, self.phase_deg, self.coherence,
                                          self.linear_gain_db, self.linear_phase_deg))  # fmt: skip


def _num(v: float) -> str:
    return "" if not math.isfinite(v) else f"{v:.6g}"


def plan(freq: float, dt: float) -> tuple[int, int, int]:
    """(settle steps, steps per segment, total steps): whole periods per segment, at least
    MIN_SEGMENT_S long; settle at least 1.5 s and two periods."""
    period_steps = 1.0 / (freq * dt)
    per_seg = max(1, math.ceil(MIN_SEGMENT_S * freq))
    seg = round(per_seg * period_steps)
    if abs(seg - per_seg * period_steps) > 1e-6 * seg:
        raise UserError(
            f"--freqs {freq:g}: {per_seg} period(s) of {freq:g} Hz are not a whole number of control periods"
            f" ({dt * 1e3:g} ms); choose a frequency that divides the control rate"
        )
    settle = max(round(1.5 / dt), round(2 * period_steps))
    return settle, seg, settle + SEGMENTS * seg


def excitation_settings(inp: str, freq: float, amplitude: float, duration_s: float) -> list:
    """Settings that replace the scenario's base motion and commands by the excitation."""
    from gimbal_ws.scenario.settings import Setting

    src = f"--input {inp}"
    sine = {"sinusoid": {"amplitude": f"{amplitude!r} {input_unit(inp)}", "frequency": f"{freq!r} Hz"}}
    base: dict[str, Any] = {}
    commands: dict[str, Any] = {"elevation": {"rate": "0 rad/s"}, "azimuth": {"rate": "0 rad/s"}}
    torque: dict[str, Any] = {}
    kind, _, axis = inp.partition(".")
    if kind == "base":
        base = {"angular_rate": {axis: sine}}
    elif kind == "cmd":
        commands[axis] = {"rate": sine}
    else:
        torque = {axis: sine}
    return [
        Setting("base", base, src),
        Setting("commands", commands, src),
        Setting("disturbance_torque", torque, src),
        Setting("mode", "stabilization", src),
        Setting("duration", f"{duration_s!r} s", src),
    ]


def linear_response(config, inp: str, out: str, delays: bool = True):
    """The discrete linear closed loop from ``inp`` to ``out`` (None where the linear per-axis model
    has no such path: cross-axis inputs); ``delays`` False: with the transport delays off."""
    from gimbal_ws.analysis import linear as analysis

    plant_p, gyro_p, ctl = config.core_objects()
    model = analysis.default_model(ctl[0], gyro_p, plant_p, config.dt)
    if not delays:
        model = analysis.without_delays(model)
    feedback = ctl[0].inner_feedback if config.loop == "cascade" else "inertial"
    kind, _, axis = inp.partition(".")
    if kind == "base" and (out, axis) in (("elevation", "j"), ("azimuth", "k")):
        return analysis.isolation_response(out, config.loop, feedback, model, discrete=True)
    if kind == "cmd" and axis == out:
        return analysis.closed_loop_rate_response(out, config.loop, feedback, model, discrete=True)
    if kind == "torque" and axis == out:
        return analysis.disturbance_response(out, config.loop, feedback, model, discrete=True)
    return None


def _evaluate(sys, freq: float, dt: float) -> complex:
    if sys is None:
        return complex(math.nan, math.nan)
    return complex(sys(np.exp(1j * 2 * math.pi * freq * dt)))


def excitation(traces, config, inp: str) -> np.ndarray:
    """The input ``inp`` at each step of a run: the base rate or command from its traces, a torque
    (not a recorded stream) sampled from the run's own profile as the plant samples it."""
    kind, _, axis = inp.partition(".")
    if kind == "base":
        return traces.base_omega[:, "ijk".index(axis)]
    if kind == "cmd":
        return traces.cmd_los_rate[:, CHANNELS.index(axis)]
    from gimbal_plant.base import DisturbanceTorque

    joint = 0 if axis == "azimuth" else 1  # DisturbanceTorque.sample: (azimuth, elevation)
    torque = DisturbanceTorque.from_spec(config.disturbance_torque)
    return np.array([torque.sample(t)[joint] for t in traces.t.tolist()], dtype=float)


def measure(
    traces, x: np.ndarray, out: str, settle: int, seg: int, dt: float, freq: float
) -> tuple[complex, float]:
    """(H = Y/X at freq, coherence) of the input x and the channel's LOS rate over the segments after
    ``settle``: Welch's estimates with a rectangular window on whole segments without overlap, each
    segment's mean removed (scipy.signal.csd, welch and coherence with window "boxcar", noverlap 0,
    detrend "constant": their scale factors cancel in both ratios), at the bin nearest ``freq``."""
    y = traces.los_rate[:, 1 if out == "elevation" else 2]
    x, y = x[settle:], y[settle:]
    n_seg = len(x) // seg
    xs = x[: n_seg * seg].reshape(n_seg, seg)
    ys = y[: n_seg * seg].reshape(n_seg, seg)
    fx = np.fft.rfft(xs - xs.mean(axis=1, keepdims=True), axis=1)
    fy = np.fft.rfft(ys - ys.mean(axis=1, keepdims=True), axis=1)
    k = int(np.argmin(np.abs(np.fft.rfftfreq(seg, dt) - freq)))
    pxy = np.mean(np.conj(fx[:, k]) * fy[:, k])
    pxx, pyy = np.mean(np.abs(fx[:, k]) ** 2), np.mean(np.abs(fy[:, k]) ** 2)
    return complex(pxy / pxx), float(np.abs(pxy) ** 2 / (pxx * pyy))


def bode_curve(freqs: list[float], dt: float) -> np.ndarray:
    """The frequencies of the Bode plot's linear curve."""
    lo, hi = min(freqs) / 2, min(max(freqs) * 2, 0.45 / dt)
    return np.logspace(math.log10(lo), math.log10(hi), 300)


@dataclass
class Linear:
    """The linear prediction at the measured frequencies and along the Bode curve (complex); where
    the run has transport delays, ``undelayed``: the curve with them off (the plot shows the phase
    they cost)."""

    at: np.ndarray
    curve_hz: np.ndarray
    curve: np.ndarray
    undelayed: np.ndarray | None = None


def _linear(scenario_path: Path, settings: list, loop: str, inp: str, out: str, freqs: list[float]):
    """Linear (or None where the per-axis model has no path from inp to out), from the config of
    the first frequency's run (the same parameters as every run's)."""
    from gimbal_ws.rundata.runconfig import from_scenario
    from gimbal_ws.scenario.loader import load_scenario

    config = from_scenario(load_scenario(scenario_path, settings=settings), loop)
    sys = linear_response(config, inp, out)
    if sys is None:
        return None
    from gimbal_ws.analysis.linear import default_model, has_delays

    curve_hz = bode_curve(freqs, config.dt)
    at = np.array([_evaluate(sys, f, config.dt) for f in freqs])
    lin = Linear(at, curve_hz, np.array([_evaluate(sys, f, config.dt) for f in curve_hz]))
    plant_p, gyro_p, ctl = config.core_objects()
    if has_delays(default_model(ctl[0], gyro_p, plant_p, config.dt)):
        plain = linear_response(config, inp, out, delays=False)
        lin.undelayed = np.array([_evaluate(plain, f, config.dt) for f in curve_hz])
    return lin


def _in_parallel(fn, *args):
    """fn(*args) in a process forked from this one (where the platform forks), as a Future, beside
    a context manager that waits for it: the caller runs its own work meanwhile."""
    import multiprocessing
    from concurrent.futures import Future, ProcessPoolExecutor

    if "fork" in multiprocessing.get_all_start_methods():
        pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork"))
        return pool, pool.submit(fn, *args)
    done: Future = Future()  # no fork: in this process, now
    try:
        done.set_result(fn(*args))
    except Exception as exc:  # noqa: BLE001 - handed to the caller by result()
        done.set_exception(exc)
    return None, done


def title(config, inp: str, out: str) -> str:
    """The Bode plot's title and the command's first line."""
    return f"{config.scenario} ({config.loop}): {inp} -> LOS rate {out}, rad/s per {input_unit(inp)}"


def run_freqresp(scenario_path: Path, inp: str, out: str, freqs: list[float], amplitude: float | None,
                 loop: str | None, settings: list | None = None,
                 bode: Path | None = None) -> tuple[list[Point], Any, Any]:  # fmt: skip
    """Measure each frequency; return the points, the linear prediction (Linear, or None) and the
    loop config; ``bode``: also draw the Bode plot there (in the process that evaluated the linear
    prediction, which has matplotlib loaded: python-control imports it)."""
    from gimbal_ws.engine.run import run_engine
    from gimbal_ws.rundata.runconfig import from_scenario
    from gimbal_ws.scenario.loader import load_scenario

    if not freqs or any(not (math.isfinite(f) and f > 0) for f in freqs):
        raise UserError(f"--freqs {freqs}: expected positive frequencies in Hz, e.g. 0.5,1,2,5")
    amp = amplitude if amplitude is not None else DEFAULT_AMPLITUDE[inp.partition(".")[0]]
    base = load_scenario(scenario_path, settings=settings)
    loop = loop or ("cascade" if len(base.loops) > 1 else base.loops[0])
    runs = []
    for freq in freqs:
        settle, seg, n = plan(freq, base.dt)
        excite = excitation_settings(inp, freq, amp, n * base.dt)
        runs.append((freq, settle, seg, [*(settings or []), *excite]))
    pool, linear = _in_parallel(_linear, scenario_path, runs[0][3], loop, inp, out, freqs)
    try:
        measured, config = [], None
        for freq, settle, seg, run_settings in runs:
            config = from_scenario(load_scenario(scenario_path, settings=run_settings), loop)
            tr = run_engine(config)
            measured.append(measure(tr, excitation(tr, config, inp), out, settle, seg, config.dt, freq))
        lin = linear.result()
        points = []
        for i, (freq, (h, coh)) in enumerate(zip(freqs, measured, strict=True)):
            hl = lin.at[i] if lin is not None else complex(math.nan, math.nan)
            known = math.isfinite(abs(hl))
            points.append(Point(freq, 20 * math.log10(abs(h)), math.degrees(np.angle(h)), coh,
                                20 * math.log10(abs(hl)) if known else math.nan,
                                math.degrees(np.angle(hl)) if known else math.nan))  # fmt: skip
        if bode is not None:
            bode.parent.mkdir(parents=True, exist_ok=True)
            args = (points, lin, title(config, inp, out), bode)
            if pool is not None:
                pool.submit(bode_png, *args).result()
            else:
                bode_png(*args)
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    return points, lin, config


def write_csv(points: list[Point], path: Path) -> None:
    path.write_text(HEADER + "\n" + "".join(p.csv() + "\n" for p in points), encoding="utf-8")


def bode_png(points: list[Point], lin: Linear | None, title: str, path: Path) -> None:
    from matplotlib.figure import Figure

    f = np.array([p.freq_hz for p in points])
    fig = Figure(figsize=(7, 7.5))
    ag, ap, ac = fig.subplots(3, 1, sharex=True, height_ratios=(3, 3, 1.3))
    if lin is not None:
        ag.semilogx(lin.curve_hz, 20 * np.log10(np.abs(lin.curve)), "-", color="tab:gray",
                    label="linear (gimbal_ws.analysis.linear)")  # fmt: skip
        ap.semilogx(lin.curve_hz, np.degrees(np.angle(lin.curve)), "-", color="tab:gray")
        if lin.undelayed is not None:  # the phase the transport delays cost: the gap to this curve
            ag.semilogx(lin.curve_hz, 20 * np.log10(np.abs(lin.undelayed)), "--", color="tab:orange",
                        label="linear, transport delays off")  # fmt: skip
            ap.semilogx(lin.curve_hz, np.degrees(np.angle(lin.undelayed)), "--", color="tab:orange")
    ag.semilogx(f, [p.gain_db for p in points], "o", color="tab:blue", label="measured (nonlinear engine)")
    ap.semilogx(f, [p.phase_deg for p in points], "o", color="tab:blue")
    ac.semilogx(f, [p.coherence for p in points], "s", color="tab:green")
    ag.set_ylabel("gain [dB]")
    ap.set_ylabel("phase [deg]")
    ac.set_ylabel("coherence")
    ac.set_ylim(0, 1.05)
    ac.set_xlabel("frequency [Hz]")
    for ax in (ag, ap, ac):
        ax.grid(True, which="both", alpha=0.3)
    ag.legend(fontsize=8)
    ag.set_title(title, fontsize=10)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.07, top=0.95, hspace=0.12)  # a fixed layout
    fig.savefig(path, dpi=100)
