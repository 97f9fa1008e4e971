"""``gimbal-ws validate FILE [FILE ...] [--set KEY=VALUE ...]``: check scenario files (with the
settings a run would be given, applied to each); print OK, or each mistake of a file on its own
line (file:line: field: what was expected).

Exit 0 when every file is valid, 2 otherwise. Nothing is written.
"""

from __future__ import annotations

import argparse
import sys

from gimbal_ws.commands import options as opt
from gimbal_ws.common import startup
from gimbal_ws.common.errors import UserError, error_lines

HELP = "check scenario files against the schema (file, line, field and what was expected on error)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="SCENARIO.yaml", help="scenario files to check")
    opt.add_set(parser)


def run(args: argparse.Namespace) -> int:
    with startup.loading():  # (gimbal_ws.common.startup)
        startup.import_numpy()
        from gimbal_ws.scenario import load_scenario

    settings = opt.parse_settings(args.settings)  # a malformed one: refused before any file
    failed = 0
    for file in args.files:
        try:
            sc = load_scenario(file, settings=settings)
        except UserError as exc:
            failed += 1
            print(error_lines("gimbal-ws validate", exc), file=sys.stderr)
            continue
        loops = "+".join(sc.loops)
        rate = sc.spec.control_rate
        print(f"OK {file}: {sc.name} ({sc.spec.mode}, {loops}, {sc.duration:g} s at {rate:g} Hz)")
    if failed and len(args.files) > 1:
        print(f"gimbal-ws validate: {failed} of {len(args.files)} files refused", file=sys.stderr)
    return 2 if failed else 0
