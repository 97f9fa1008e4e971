"""``gimbal-ws plot FILE [MORE ...] -o OUT.png``: LOS rate against command, error, voltage,
disturbance torques and joint angles of one or more recorded runs, overlaid with legends.

Each argument is an .mcap file, a bag directory, or a folder of bags (what ``run`` writes): every
bag of a folder is overlaid."""

from __future__ import annotations

import argparse
import sys

from gimbal_ws.commands import options as opt
from gimbal_ws.commands.inspect import SKIPPED_EXIT
from gimbal_ws.common.errors import UserError

HELP = "plot recorded runs (LOS rate vs command, error, voltage, disturbance, joint angles) to a PNG"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    opt.add_recordings(parser, "recorded runs to overlay (a folder: all its bags)", many=True)
    opt.add_out(parser, "output PNG", required=True, short=True, metavar="OUT.png")


def run(args: argparse.Namespace) -> int:
    from gimbal_ws.recording.reader import find_recordings
    from gimbal_ws.report.plotting import plot_runs, run_label
    from gimbal_ws.rundata.load import load_traces

    if args.out.suffix.lower() != ".png":
        raise UserError(f"{args.out}: output must be a .png file")
    found = [rec for file in args.files for rec in find_recordings(file)]
    runs, skipped = [], []
    for rec in found:
        try:
            traces = load_traces(rec.mcap)
        except UserError as exc:
            if len(found) == 1:
                raise
            skipped.append(f"{rec.name}: {exc}")
            continue
        label = run_label(traces, rec.name)
        cut = traces.metadata["source"]["extent"].line()
        runs.append((f"{label} ({cut})" if cut else label, traces))
    if not runs:
        raise UserError(f"none of the {len(found)} recordings can be plotted:\n" + "\n".join(skipped))
    try:
        plot_runs(runs, args.out)
    except OSError as exc:
        raise UserError(f"{args.out}: cannot write ({exc.strerror})") from None
    print(args.out)
    for line in skipped:
        print(f"gimbal-ws plot: skipped {line}", file=sys.stderr)
    return SKIPPED_EXIT if skipped else 0
