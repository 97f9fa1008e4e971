"""Step-response and error metrics of a run, per channel (definitions in docs/scenarios.md#metrics).

Rate runs judge the true inertial LOS rate (ω_Ae for elevation, ω_Ad for azimuth) against the LOS-rate
command; tracking runs judge the integrated LOS angle against the angle command. Reported in deg/s or
deg. Step metrics refer to the command's final value r_f and its last change t_s (0 for a step at t = 0):

- overshoot_pct: largest excursion beyond r_f on the far side from the response's value at t_s, in %
  of |r_f| (0 when it never passes r_f).
- rise_time_s: 10 % -> 90 % of the way from y(t_s) to r_f (first crossings, linearly interpolated);
  NaN if 90 % is never reached.
- settling_time_s: from t_s to the last exit from the band |y - r_f| <= band * |r_f| (interpolated);
  NaN when the response is outside the band at the end of the run (never settled).
- steady_state_error: mean of r - y over the last ``window`` fraction of the run (signed).
- rms_error: sqrt(mean((r - y)^2)) over the whole run.
- los_jitter_urad: LOS jitter, the RMS about its mean of the LOS angle error (the integrated inertial
  LOS angle minus the commanded angle: the integral of the rate command in rate runs) over the last
  ``jitter_window`` fraction of the run (default 0.5: after the transient), in µrad.
- saturated_s, current_limited_s, at_stop_s: seconds of the run the channel's drive applied its
  voltage limit, its current foldback was active, the joint was past its travel (a hard stop), each
  step judged by the plant's own kernels (gimbal_plant.kernels.drive_limits, at_stop) on the recorded
  command and joint state, as the plant's /diagnostics count them; NaN when the run's plant
  parameters are not recorded.
- no_command_s, gyro_lost_s: seconds of the run without a recorded voltage command for the channel's
  joint (a controller skipping steps for a stale gyro) and without a gyro sample (a gyro_dropout),
  steps times dt (docs/scenarios.md#faults); in a realtime run, counted before its traces are held
  (plant samples without a controller's answer or a gyro sample, lost ones included).
Step metrics are NaN when r_f = 0 (e.g. vibration runs: judge rms_error), when the command keeps
changing (last change after the first half of the run), or when y(t_s) already equals r_f.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from gimbal_common.names import CHANNELS

from gimbal_plant import kernels as pk
from gimbal_ws.rundata.layout import FIELD, column
from gimbal_ws.rundata.traces import RunTraces

RAD2DEG = 180.0 / math.pi
NAN = math.nan

# The numeric metrics of each channel's row (module docstring), in the row's order.
STEP_METRICS = ("overshoot_pct", "rise_time_s", "settling_time_s")
ERROR_METRICS = ("steady_state_error", "rms_error")
LIMIT_METRICS = ("saturated_s", "current_limited_s", "at_stop_s")
MISSING_METRICS = ("no_command_s", "gyro_lost_s")
CHANNEL_METRICS = (
    *STEP_METRICS, *ERROR_METRICS, "max_abs_error", "los_jitter_urad", "peak_voltage_V", "peak_current_A",
    *LIMIT_METRICS, *MISSING_METRICS,
)  # fmt: skip
_ERROR_UNIT = "deg/s or deg"  # the commanded quantity's: deg/s in rate runs, deg in tracking runs
METRIC_UNITS = {
    "overshoot_pct": "%", "rise_time_s": "s", "settling_time_s": "s", "steady_state_error": _ERROR_UNIT,
    "rms_error": _ERROR_UNIT, "max_abs_error": _ERROR_UNIT, "los_jitter_urad": "µrad",
    "peak_voltage_V": "V", "peak_current_A": "A", **dict.fromkeys((*LIMIT_METRICS, *MISSING_METRICS), "s"),
}  # fmt: skip
# How a run's summary names the seconds at a limit or without input (LIMIT_METRICS, MISSING_METRICS).
LIMIT_WORDS = {
    "saturated_s": "voltage saturated",
    "current_limited_s": "current limited",
    "at_stop_s": "at stop",
    "no_command_s": "no command",
    "gyro_lost_s": "gyro lost",
}


def _crossing(t: np.ndarray, y: np.ndarray, level: float, sign: float) -> float:
    """First time s*(y - level) >= 0, interpolated between samples; NaN if never."""
    above = sign * (y - level) >= 0
    if not above.any():
        return NAN
    k = int(np.argmax(above))
    if k == 0:
        return float(t[0])
    y0, y1 = y[k - 1], y[k]
    return float(t[k - 1] + (level - y0) / (y1 - y0) * (t[k] - t[k - 1]))


def step_metrics(
    t: np.ndarray,
    y: np.ndarray,
    target: float,
    *,
    t_step: float = 0.0,
    band: float = 0.02,
) -> dict[str, float]:
    """Overshoot (%), 10-90 % rise time and settling time (s) of ``y`` towards ``target`` from ``t_step``."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    out = dict.fromkeys(STEP_METRICS, NAN)
    if not math.isfinite(target) or abs(target) < 1e-12:
        return out
    sel = t >= t_step - 1e-12
    t, y = t[sel], y[sel]
    if t.size < 2:
        return out
    y0 = float(y[0])
    delta = target - y0
    if abs(delta) < 1e-12 * abs(target):
        return out
    s = 1.0 if delta > 0 else -1.0
    out["overshoot_pct"] = float(max(0.0, np.max(s * (y - target))) / abs(target) * 100.0)
    t10 = _crossing(t, y, y0 + 0.1 * delta, s)
    t90 = _crossing(t, y, y0 + 0.9 * delta, s)
    out["rise_time_s"] = t90 - t10 if math.isfinite(t90) else NAN
    tol = band * abs(target)
    outside = np.abs(y - target) > tol
    if outside[-1]:
        return out
    if not outside.any():
        out["settling_time_s"] = 0.0
        return out
    k = int(np.nonzero(outside)[0][-1])  # last sample outside; k + 1 is inside
    e0, e1 = abs(y[k] - target), abs(y[k + 1] - target)
    frac = (e0 - tol) / (e0 - e1) if e0 != e1 else 1.0
    out["settling_time_s"] = float(t[k] + frac * (t[k + 1] - t[k]) - t[0])
    return out


def error_metrics(t: np.ndarray, y: np.ndarray, r: np.ndarray, window: float = 0.1) -> dict[str, float]:
    """Steady-state error (mean of r - y over the last ``window`` of the run) and RMS error."""
    t = np.asarray(t, dtype=float)
    e = np.asarray(r, dtype=float) - np.asarray(y, dtype=float)
    t_from = t[-1] - window * (t[-1] - t[0])
    tail = e[t >= t_from - 1e-12]
    return {"steady_state_error": float(np.mean(tail)), "rms_error": float(np.sqrt(np.mean(e**2)))}


def los_jitter(t: np.ndarray, angle_error: np.ndarray, window: float = 0.5) -> float:
    """RMS about its mean of ``angle_error`` (rad) over the last ``window`` of the run, in µrad."""
    t = np.asarray(t, dtype=float)
    e = np.asarray(angle_error, dtype=float)
    tail = e[t >= t[-1] - window * (t[-1] - t[0]) - 1e-12]
    return float(np.sqrt(np.mean((tail - np.mean(tail)) ** 2)) * 1e6)


def _integral(t: np.ndarray, rate: np.ndarray) -> np.ndarray:
    """Cumulative trapezoidal integral of ``rate`` from t[0] (0 where the command is absent)."""
    r = np.asarray(rate, dtype=float)
    if not np.isfinite(r).all():  # nan_to_num of finite values is the values
        r = np.nan_to_num(r)
    out = np.zeros_like(r)
    out[1:] = np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(t))
    return out


def _last_change(t: np.ndarray, r: np.ndarray) -> float | None:
    """Time of the command's last change (t[0] if constant), None if it changes in the second half."""
    changes = np.nonzero(np.abs(np.diff(r)) > 1e-12 * max(1.0, float(np.max(np.abs(r)))))[0]
    if changes.size == 0:
        return float(t[0])
    t_s = float(t[changes[-1] + 1])
    return t_s if t_s <= t[0] + 0.5 * (t[-1] - t[0]) else None


def compute_metrics(
    traces: RunTraces,
    *,
    channels: list[str] | None = None,
    band: float | None = None,
    window: float | None = None,
) -> list[dict[str, Any]]:
    """Metrics of a run from its traces, one dict per judged channel: the engine's traces in memory
    (``run_engine``) or a recording loaded back (``gimbal_ws.rundata.load.load_traces``) give the same
    rows. Settings default to ``traces.metadata['metrics']``, then 2 % / 10 %.

    Besides the step and error metrics (module docstring): ``max_abs_error``, ``command_final`` (the
    command's last value), ``peak_voltage_V``, ``peak_current_A`` (the recorded armature current,
    /gimbal/motor/current; NaN in recordings without it) and ``peak_static_disturbance_Nm`` (the
    largest |eq-15 torque|, None when not recorded)."""
    meta = traces.metadata or {}
    run = traces.run
    settings = meta.get("metrics") if isinstance(meta.get("metrics"), dict) else {}
    channels = channels or settings.get("channels") or list(CHANNELS)
    band = band if band is not None else float(settings.get("settling_band", 0.02))
    window = window if window is not None else float(settings.get("steady_state_window", 0.1))
    response, command, _si = run.judged
    unit = "deg" if run.kind == "angle" else "deg/s"
    jitter_window = float(settings.get("jitter_window", 0.5))
    t = traces.t
    plant_par = _plant_kernel_params(meta)
    dt = float(t[1] - t[0]) if t.size > 1 else NAN
    rows = []
    for channel in channels:
        joint = column("voltage", channel)
        y = getattr(traces, response)[:, column(response, channel)] * RAD2DEG
        r = getattr(traces, command)[:, column(command, channel)] * RAD2DEG
        row: dict[str, Any] = {
            "scenario": run.scenario,
            "loop": run.loop,
            "channel": channel,
            "kind": run.kind,
            "unit": unit,
        }
        t_s = _last_change(t, r)
        if t_s is None:
            row.update(dict.fromkeys(STEP_METRICS, NAN))
        else:
            row.update(step_metrics(t, y, float(r[-1]), t_step=t_s, band=band))
        row.update(error_metrics(t, y, r, window))
        row["max_abs_error"] = float(np.max(np.abs(r - y)))
        los = column("los_angle", channel)
        if run.kind == "angle":
            angle_error = traces.los_angle[:, los] - np.nan_to_num(traces.cmd_los_angle[:, los])
        else:
            angle_error = traces.los_angle[:, los] - _integral(t, traces.cmd_los_rate[:, los])
        row["los_jitter_urad"] = los_jitter(t, angle_error, jitter_window)
        row["command_final"] = float(r[-1])
        row["peak_voltage_V"] = _peak(traces.voltage[:, joint])
        row["peak_current_A"] = _peak(traces.motor_current[:, column("motor_current", channel)])
        static = _peak(traces.disturbance_static[:, column("disturbance_static", channel)])
        row["peak_static_disturbance_Nm"] = static if math.isfinite(static) else None
        row.update(limit_seconds(traces, channel, plant_par, dt))
        held = meta.get("missing_s")  # realtime: counted before the traces were held (batch)
        row.update(
            held[channel]
            if isinstance(held, dict) and channel in held
            else missing_seconds(traces, channel, dt)
        )
        rows.append(row)
    return rows


_LIMIT_PARAMS = {  # joint -> (voltage limit, current limit, R, K_e, travel): the kernels' P_* layout
    "azimuth": (pk.P_VLIM_AZ, pk.P_ILIM_AZ, pk.P_R_AZ, pk.P_KE_AZ, pk.P_TRAVEL_AZ),
    "elevation": (pk.P_VLIM_EL, pk.P_ILIM_EL, pk.P_R_EL, pk.P_KE_EL, pk.P_TRAVEL_EL),
}


def _plant_kernel_params(meta: dict[str, Any]) -> tuple[float, ...] | None:
    """The run's plant parameters in the kernels' layout, from ``metadata['params']['plant']`` (the
    plant node's recorded parameters; the engine's traces carry the same), None if absent or invalid."""
    from gimbal_plant.params import PlantParams
    from gimbal_plant.plant import pack_params

    packed = meta.get("plant_kernel_params")  # the engine's traces carry them packed
    if isinstance(packed, tuple) and len(packed) == pk.N_PARAMS:
        return packed
    params = meta.get("params")
    flat = params.get("plant") if isinstance(params, dict) else None
    if not isinstance(flat, dict):
        return None
    known = PlantParams().to_flat()
    try:
        return pack_params(PlantParams.from_flat({k: v for k, v in flat.items() if k in known}))
    except (ValueError, TypeError):
        return None


def limit_seconds(
    traces: RunTraces, channel: str, plant_par: tuple[float, ...] | None, dt: float
) -> dict[str, float]:
    """``saturated_s``, ``current_limited_s``, ``at_stop_s`` of one channel (module docstring): each
    step with a recorded voltage command and joint state, judged by the plant's kernels, times dt."""
    if plant_par is None or not math.isfinite(dt):
        return dict.fromkeys(LIMIT_METRICS, NAN)
    j = column("voltage", channel)
    vlim, ilim, r, ke, travel = (plant_par[i] for i in _LIMIT_PARAMS[channel])
    drive = (vlim, ilim, r, ke)
    v, q, q_d = traces.voltage[:, j], traces.joint_position[:, j], traces.joint_velocity[:, j]
    m_d = traces.motor_velocity[:, j]
    if np.isfinite(m_d).any():  # a structural mode: the drive sees the motor's rate (kernels.motor_rates)
        q_d = m_d
    from gimbal_ws.engine import jit

    compiled = jit.limit_counts()  # the same kernel compiled (the same counts, ~100x faster), or None
    if compiled is not None:
        arrays = (np.ascontiguousarray(a, dtype=float) for a in (v, q, q_d))
        sat, cur, stop = compiled(*arrays, *drive, travel)
    else:
        sat, cur, stop = pk.limit_counts(v.tolist(), q.tolist(), q_d.tolist(), *drive, travel)
    return {"saturated_s": sat * dt, "current_limited_s": cur * dt, "at_stop_s": stop * dt}


def missing_seconds(traces: RunTraces, channel: str, dt: float) -> dict[str, float]:
    """``no_command_s`` and ``gyro_lost_s`` of one channel (module docstring); NaN for a topic the
    recording does not have at all (a by-hand ``gimbal-ws record`` of a few topics)."""
    if not math.isfinite(dt):
        return dict.fromkeys(MISSING_METRICS, NAN)
    source = (traces.metadata or {}).get("source")
    recorded = source.get("topics") if isinstance(source, dict) else None

    def seconds(name: str, missing: np.ndarray) -> float:
        if recorded is not None and FIELD[name].source.topic not in recorded:
            return NAN
        return int(missing.sum()) * dt

    gyro_nan = np.isnan(traces.gyro)
    return {
        "no_command_s": seconds("voltage", np.isnan(traces.voltage[:, column("voltage", channel)])),
        # a step without a sample: all its axes NaN (none when no axis is NaN anywhere)
        "gyro_lost_s": seconds("gyro", gyro_nan.all(axis=1) if gyro_nan.any() else gyro_nan[:0]),
    }


def missing_by_channel(traces: RunTraces) -> dict[str, dict[str, float]]:
    """missing_seconds of both channels (a realtime run's, before its traces are held)."""
    t = traces.t
    dt = float(t[1] - t[0]) if t.size > 1 else NAN
    return {channel: missing_seconds(traces, channel, dt) for channel in CHANNELS}


def _peak(x: np.ndarray) -> float:
    """max |x| over the recorded samples; NaN when none was recorded."""
    if x.size:
        peak = float(np.max(np.abs(x)))
        if math.isfinite(peak):  # every sample finite (a NaN or an infinity would be the max)
            return peak
    finite = np.isfinite(x)
    return float(np.max(np.abs(x[finite]))) if finite.any() else NAN


def to_jsonable(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """NaN and infinities become None (JSON null): JSON has no NaN."""
    return [
        {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}
        for row in rows
    ]


def write_metrics_json(rows: list[dict[str, Any]], path: str | Path) -> None:
    Path(path).write_text(json.dumps(to_jsonable(rows), indent=2, allow_nan=False) + "\n", encoding="utf-8")
