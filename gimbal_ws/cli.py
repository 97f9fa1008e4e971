"""The ``gimbal-ws`` command line: one verb per module in ``gimbal_ws.commands``.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``.
User mistakes raise ``UserError`` and are printed as one line with a non-zero exit, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from gimbal_ws.errors import RunFailed, UserError

VERBS = ("run", "paper", "study", "freqresp", "inspect", "export", "plot", "validate", "analyze", "param")


def _load(verb: str):
    try:
        return importlib.import_module(f"gimbal_ws.commands.{verb}")
    except ModuleNotFoundError as exc:
        if exc.name == f"gimbal_ws.commands.{verb}":
            return None
        raise


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gimbal-ws",
        description="Two-axis gimbal simulator on ROS 2 Jazzy: run, record, inspect, report.",
    )
    sub = parser.add_subparsers(dest="verb", metavar="VERB")
    sub.required = True
    for verb in VERBS:
        module = _load(verb)
        if module is None:
            p = sub.add_parser(verb, help="(not built yet)")
            p.set_defaults(_module=None)
            continue
        p = sub.add_parser(verb, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_module=module)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args._module is None:
        print(f"gimbal-ws {args.verb}: not built yet in this version", file=sys.stderr)
        return 3
    try:
        return int(args._module.run(args) or 0)
    except UserError as exc:
        print(f"gimbal-ws {args.verb}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except RunFailed as exc:
        print(f"gimbal-ws {args.verb}: run failed: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"gimbal-ws {args.verb}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
