"""gimbal-ws up: the whole node graph for interactive use, in your ROS domain (``ros2 launch``).

Without a scenario every node runs with its package's parameter files (``config/*.yaml``: still
base, zero command, cascade loop); with one, with the parameters the runner would give it, for one
loop (``--loop``; of a scenario with both loops, cascade unless chosen; ``up`` says which). Realtime
by default (as on hardware); ``--mode lockstep`` steps deterministically. ``--record DIR`` records
every topic (the runner's bag format, with a scenario its metadata too); ``--composed`` runs every
node in one process (in real time the default where the cores hold too few for one process per
node; ``--process-per-node`` overrides); ``--foxglove [[HOST:]PORT]``
serves every topic to Foxglove (ws://localhost:PORT, default 8765; HOST 0.0.0.0 for every
interface, without authentication). Ctrl-C stops everything cleanly. A scenario runs for its
``duration`` (``--set duration=...`` changes it): the plant then reports its last step and ``up``
stops the recorder, then every node, and exits 0 (1 if the run fell short: ``live.up.verdict``),
rather than leave a graph up that publishes nothing.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from gimbal_ws.commands import options as opt
from gimbal_ws.commands.argtypes import LOOPBACK, host_port
from gimbal_ws.common.errors import UserError

HELP = "start the whole graph in your ROS domain for interactive use (the ros2 launch of this venv)"
FOXGLOVE_PORT = 8765


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=Path, nargs="?", help="scenario YAML (default: the nodes' own defaults)")
    opt.add_mode(p, default="realtime")
    opt.add_loop(p, "with a scenario: which loop (default: the scenario's; of one with both, cascade)")
    p.add_argument("--record", type=Path, metavar="DIR", help="record every topic to this bag directory")
    p.add_argument(
        "--foxglove",
        type=host_port,
        nargs="?",
        const=(LOOPBACK, FOXGLOVE_PORT),
        metavar="[HOST:]PORT",
        help=f"serve every topic to Foxglove on ws://HOST:PORT (default {LOOPBACK}:{FOXGLOVE_PORT}; "
        "HOST 0.0.0.0: every interface, which the bridge serves without authentication)",
    )
    opt.add_graph_kind(p)
    opt.add_set(p)
    p.add_argument(
        "--run-dir",
        type=Path,
        help="where the nodes' parameter files go (default runs/up-<time>)",
    )


def run(args: argparse.Namespace) -> int:
    from gimbal_ws.live.up import bring_up

    if args.scenario is not None and not args.scenario.is_file():
        raise UserError(f"{args.scenario}: no such scenario file")
    if args.settings and args.scenario is None:
        raise UserError("--set changes a scenario: give one (without, each node runs its config/*.yaml)")
    if args.record is not None and args.record.exists():
        raise UserError(f"{args.record} exists: a bag directory holds one recording")
    run_dir = args.run_dir or Path("runs") / f"up-{time.strftime('%Y%m%d-%H%M%S')}"
    return bring_up(
        args.scenario,
        loop=args.loop,
        mode=args.mode,
        record=args.record,
        foxglove_port=args.foxglove[1] if args.foxglove else None,
        foxglove_host=args.foxglove[0] if args.foxglove else LOOPBACK,
        run_dir=run_dir,
        settings=opt.parse_settings(args.settings),
        composed=args.composed,
    )
