"""The ``gimbal-ws`` command line: one verb per module in ``gimbal_ws.commands``.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``.
User mistakes raise ``UserError`` and are printed one line per mistake with a non-zero exit, never a
traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys

from gimbal_ws.common import startup
from gimbal_ws.common.errors import RunFailed, UserError, error_lines

VERBS = (
    "run", "paper", "study", "tune", "sensitivity", "freqresp", "inspect", "export", "plot", "validate",
    "analyze", "allan", "budget", "up", "topic", "node", "param", "record", "daemon",
)  # fmt: skip


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("gimbal_ws")
    except PackageNotFoundError:
        return "unknown (not installed)"


class _VersionAction(argparse.Action):
    """``--version``, looked up only when asked for: importlib.metadata costs every other command
    (2.7 s of a ``topic echo``'s imports on the loaded 2-core machine, ~0.1 s on a quiet one)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):  # noqa: A002
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        print(f"{parser.prog} {_version()}")  # on stdout, as argparse's own version action
        parser.exit()


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every verb, or (``only``) of that verb alone: a command imports only its own
    module (``gimbal-ws topic list`` must not pay for matplotlib)."""
    parser = argparse.ArgumentParser(
        prog="gimbal-ws",
        description="Two-axis gimbal simulator on ROS 2 Jazzy: run, record, inspect, report.",
    )
    parser.add_argument("--version", action=_VersionAction, help="show the version and exit")
    sub = parser.add_subparsers(dest="verb", metavar="VERB")
    sub.required = True
    for verb in VERBS:
        if only is not None and verb != only:
            sub.add_parser(verb)
            continue
        module = importlib.import_module(f"gimbal_ws.commands.{verb}")
        p = sub.add_parser(verb, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_module=module)
    return parser


def main(argv: list[str] | None = None) -> int:
    if argv is None:  # the command itself, not a caller's main(words): the process ends with it
        startup.command_process()
    words = sys.argv[1:] if argv is None else argv
    verb = next((w for w in words if not w.startswith("-")), None)
    parser = build_parser(verb if verb in VERBS else None)
    args = parser.parse_args(argv)
    code = _verb(args)
    startup.done(code)  # a verb that asked to: the process ends here (gimbal_ws.common.startup)
    return code


def _verb(args: argparse.Namespace) -> int:
    """The verb's exit code; a user's mistake or a failed run printed, never a traceback."""
    try:
        return int(args._module.run(args) or 0)
    except UserError as exc:
        print(error_lines(f"gimbal-ws {args.verb}", exc), file=sys.stderr)
        return exc.exit_code
    except RunFailed as exc:
        print(f"gimbal-ws {args.verb}: failed: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        if getattr(args._module, "STOPS_ON_CTRL_C", False):  # a verb that runs until Ctrl-C
            return 0
        print(f"gimbal-ws {args.verb}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `gimbal-ws topic echo ... | head`: the reader left
        with contextlib.suppress(OSError):
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - no flush error at exit
        return 0
    finally:
        startup.exiting()


if __name__ == "__main__":
    sys.exit(main())
