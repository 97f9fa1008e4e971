"""``gimbal-ws analyze``: linear analysis of both loops from the parameter files
(gimbal_ws.analysis.linear)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from gimbal_ws.commands import options as opt
from gimbal_ws.common.errors import UserError

HELP = "linear analysis (margins, bandwidths, isolation, tracking poles) of both loops, with Bode plots"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", type=Path, help="controller parameter YAML (default: package defaults)")
    parser.add_argument("--gyro-params", type=Path, help="gyro parameter YAML (default: package defaults)")
    parser.add_argument("--plant-params", type=Path, help="plant parameter YAML (default: package defaults)")
    opt.add_out(parser, "output directory (default: analysis)", default=Path("analysis"))


def _load(args: argparse.Namespace):
    from gimbal_control.params import ControllerParams, load_controller_params
    from gimbal_sensors.params import GyroParams, load_gyro_params

    from gimbal_ws.analysis.linear import default_model

    try:
        ctrl = load_controller_params(args.params) if args.params else ControllerParams()
        gyro = load_gyro_params(args.gyro_params) if args.gyro_params else GyroParams()
        plant = None
        if args.plant_params:
            from gimbal_plant.params import load_plant_params

            plant = load_plant_params(args.plant_params)
    except ValueError as exc:  # every ParameterError is a ValueError naming file, field and rule
        raise UserError(str(exc).splitlines()[0]) from None
    try:
        return default_model(ctrl, gyro, plant)
    except ValueError as exc:
        raise UserError(str(exc)) from None


def run(args: argparse.Namespace) -> int:
    from gimbal_ws.analysis import linear as analysis_report

    model = _load(args)
    out: Path = args.out
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"--out {out}: cannot create: {exc.strerror}") from None
    summary = analysis_report.summarize(model)
    (out / "analysis.json").write_text(json.dumps(_jsonable(summary), indent=2) + "\n")
    (out / "analysis.md").write_text(analysis_report.markdown(summary))
    pngs = analysis_report.bode_plots(model, out)
    print(f"wrote {out / 'analysis.json'}, {out / 'analysis.md'}, " + ", ".join(str(p) for p in pngs))
    for row in summary["rows"]:
        if not row["tracking"]["stable"]:
            print(
                f"note: tracking loop (T = {row['tracking']['time_constant_s']} s) around the "
                f"{row['channel']} {row['structure']} loop is UNSTABLE"
            )
    return 0


def _jsonable(x: Any) -> Any:
    import numpy as np

    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.bool_):
        return bool(x)
    return x
