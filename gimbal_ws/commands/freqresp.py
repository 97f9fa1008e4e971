"""gimbal-ws freqresp: stepped-sine frequency response of the nonlinear loop, beside the linear one."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from gimbal_common.names import CHANNELS

from gimbal_ws.commands import options as opt
from gimbal_ws.common.errors import UserError

HELP = "measure a frequency response of the nonlinear loop by stepped sines (with the linear prediction)"
INPUTS = ("base.i", "base.j", "base.k", "cmd.elevation", "cmd.azimuth", "torque.elevation", "torque.azimuth")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=Path, help="scenario YAML: parameters and operating point")
    p.add_argument("--input", required=True, choices=INPUTS, help="what is excited")
    p.add_argument("--output", required=True, choices=CHANNELS, help="LOS rate of this channel")
    p.add_argument("--freqs", required=True, help="frequencies in Hz, comma-separated (e.g. 0.5,1,2,5)")
    p.add_argument(
        "--amplitude",
        help='sine amplitude with a unit: a rate for base.* and cmd.* (default "1 deg/s"), a torque for'
        ' torque.* (default "0.01 N m")',
    )
    opt.add_loop(p, "default: the scenario's (cascade if both)")
    opt.add_out(
        p, "output directory of freqresp.csv and freqresp.png (default runs/<scenario>-freqresp-<time>)"
    )
    opt.add_force(p, "freqresp.csv and freqresp.png in --out (only those)")
    opt.add_set(p)


def _freqs(text: str) -> list[float]:
    try:
        out = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise UserError(
            f"--freqs {text}: expected numbers in Hz separated by commas, e.g. 0.5,1,2,5"
        ) from None
    if not out or any(not (math.isfinite(f) and f > 0) for f in out):
        raise UserError(f"--freqs {text}: expected positive frequencies in Hz, e.g. 0.5,1,2,5")
    return out


def _amplitude(text: str | None, inp: str) -> float | None:
    if text is None:
        return None
    from gimbal_ws.scenario import units

    dim = units.TORQUE if inp.startswith("torque.") else units.ANGULAR_RATE
    return units.positive(text, dim, f"--amplitude {text}")


OUTPUTS = ("freqresp.csv", "freqresp.png")


def run(args: argparse.Namespace) -> int:
    from gimbal_ws.analysis.frequency_response import run_freqresp, title, write_csv
    from gimbal_ws.commands.outdir import default_out, refuse_or_replace

    freqs = _freqs(args.freqs)
    amp = _amplitude(args.amplitude, args.input)
    settings = opt.parse_settings(args.settings)
    if args.out is None:
        from gimbal_ws.scenario import load_scenario

        args.out = default_out(f"{load_scenario(args.scenario, settings=settings).name}-freqresp")
    refuse_or_replace(args.out, set(OUTPUTS), args.force)
    points, lin, config = run_freqresp(
        args.scenario, args.input, args.output, freqs, amp, args.loop, settings,
        bode=args.out / "freqresp.png",
    )  # fmt: skip
    write_csv(points, args.out / "freqresp.csv")
    print(title(config, args.input, args.output))
    print(f"{'f Hz':>7} {'gain dB':>9} {'phase':>8} {'coh':>6} {'lin dB':>8} {'lin ph':>8}")
    for p in points:
        print(f"{p.freq_hz:7.3g} {p.gain_db:9.2f} {p.phase_deg:8.1f} {p.coherence:6.3f} "
              f"{p.linear_gain_db:8.2f} {p.linear_phase_deg:8.1f}")  # fmt: skip
    print(f"wrote {args.out / 'freqresp.csv'} and {args.out / 'freqresp.png'}")
    return 0
