"""gimbal-ws allan: overlapping Allan deviation of gyro rates and the IEEE-952 fit of their noise."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from gimbal_ws.commands import options as opt
from gimbal_ws.commands.argtypes import positive_float
from gimbal_ws.common.errors import UserError

HELP = "Allan deviation of a recording's gyro axes or of a gyro grade at rest, with the IEEE-952 fit"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("recording", nargs="?", type=Path, help="a run's MCAP: its /gimbal/gyro axes (r, e, d)")
    p.add_argument(
        "--preset", metavar="NAME",
        help="instead: the gyro model of this grade at rest (mems_consumer, mems_tactical, fog_tactical,"
        " fog_navigation; docs/sensors.md)",
    )  # fmt: skip
    p.add_argument("--duration", default="400 s", help="--preset: record length (default 400 s)")
    p.add_argument(
        "--rate", type=positive_float, default=1000.0, help="--preset: sample rate, Hz (default 1000)"
    )
    p.add_argument("--seed", type=int, default=0, help="--preset: noise seed (default 0)")
    opt.add_out(p, "output directory: allan.csv, fit.json, allan.png (default allan_<name>)")


def _duration(text: str) -> float:
    from gimbal_ws.scenario import units

    return units.positive(text, units.TIME, f"--duration {text}", 'e.g. "400 s"')


def _preset_rates(name: str, duration: float, rate: float, seed: int):
    from gimbal_sensors.params import GyroParams

    from gimbal_sensors import grades
    from gimbal_ws.analysis.allan import MIN_CLUSTERS, gyro_at_rest

    try:
        params = GyroParams.from_flat(grades.flat_fields(name), source=f"--preset {name}")
    except ValueError as exc:
        raise UserError(f"--preset {name}: {getattr(exc, 'rule', exc)}") from None
    dt = 1.0 / rate
    n = round(duration * rate)
    if n < 2 * MIN_CLUSTERS:
        raise UserError(
            f"--duration {duration:g} s at --rate {rate:g} Hz: fewer than {2 * MIN_CLUSTERS} samples"
        )
    return gyro_at_rest(params, dt, n, seed), dt, grades.GRADES[name]


def _recording_rates(path: Path):
    import numpy as np

    from gimbal_ws.rundata.load import load_traces

    if not path.is_file():
        raise UserError(f"{path}: no such recording")
    traces = load_traces(path)
    dt = traces.run.dt
    if not (math.isfinite(dt) and dt > 0):
        raise UserError(f"{path}: the recording gives no control period (run metadata)")
    y = traces.gyro
    have = np.isfinite(y).all(axis=1)
    if have.sum() < 6:
        raise UserError(f"{path}: fewer than 6 gyro samples")
    first, last = int(np.argmax(have)), len(have) - int(np.argmax(have[::-1]))
    y = traces.held().gyro[first:last]
    gaps = int((~have[first:last]).sum())
    return y, dt, gaps


def run(args: argparse.Namespace) -> int:
    from gimbal_ws.analysis import allan

    if (args.recording is None) == (args.preset is None):
        raise UserError("give a recording (FILE.mcap) or --preset NAME, not both and not neither")
    note = ""
    if args.preset is not None:
        duration = _duration(args.duration)
        rates, dt, grade = _preset_rates(args.preset, duration, args.rate, args.seed)
        source = f"preset {args.preset} at rest, {duration:g} s at {args.rate:g} Hz, seed {args.seed}"
        name = args.preset
        note = (
            f"{args.preset}: datasheet ARW {grade.arw_deg_per_sqrt_h:g} deg/sqrt(h), bias instability "
            f"{grade.bias_instability_deg_per_h:g} deg/h (its Allan minimum near tau = "
            f"{grade.allan_minimum_tau_s():.0f} s)"
        )
    else:
        rates, dt, gaps = _recording_rates(args.recording)
        source = f"{args.recording} /gimbal/gyro"
        name = args.recording.stem
        if gaps:
            note = f"{gaps} missing gyro samples held at the last value"
    result = allan.analyse(rates, dt, source)
    out = args.out or Path(f"allan_{name}")
    out.mkdir(parents=True, exist_ok=True)
    allan.write_csv(result, out / "allan.csv")
    (out / "fit.json").write_text(json.dumps(allan.fit_record(result), indent=2) + "\n")
    allan.plot(result, out / "allan.png", f"Allan deviation: {source}")
    print(f"Allan deviation of {source} ({result.duration_s:g} s)")
    if note:
        print(note)
    print(f"{'axis':>4} {'ARW deg/sqrt(h)':>16} {'B deg/h':>12} {'at tau s':>9} {'RRW deg/h/sqrt(h)':>18}")
    for axis, fit in result.fits.items():
        arw = "-" if fit.arw_deg_per_sqrt_h is None else f"{fit.arw_deg_per_sqrt_h:.4g}"
        if fit.bias_instability_deg_per_h is None:
            b, at = "n/r", "-"
        else:
            b, at = f"{fit.bias_instability_deg_per_h:.4g}", f"{fit.bias_instability_tau_s:.3g}"
        k = fit.rate_random_walk_deg_per_h_per_sqrt_h
        rrw = "-" if k is None else f"{k:.3g}"
        print(f"{axis:>4} {arw:>16} {b:>12} {at:>9} {rrw:>18}")
    unresolved = [(a, f) for a, f in result.fits.items() if f.bias_instability_deg_per_h is None]
    if unresolved:
        bounds = ", ".join(f"{a} {f.bias_instability_bound_deg_per_h:.3g}" for a, f in unresolved)
        print(f"B n/r: the Allan minimum is not resolved in this record (it must lie at tau <= duration/"
              f"{allan.B_CLUSTERS}); the curve's lowest point / 0.664, deg/h: {bounds}")  # fmt: skip
    print(f"wrote {out / 'allan.csv'}, {out / 'fit.json'} and {out / 'allan.png'}")
    return 0
