"""budget: ``gimbal-ws budget`` of the tracked-vehicle sight (every error source alone, all on, none,
the loop filters each off, on the study machinery: whole command to its table), beside one engine run
of the same scenario, the unit its time is best read in."""

from __future__ import annotations

from .commands import run_argv, scenario
from .harness import Case, Group

SCENARIO = "sight_tracked_vehicle"


def groups(quick: bool) -> list[Group]:
    return [
        Group(
            [
                Case(
                    "budget",
                    f"budget {SCENARIO} (its 4 s runs, also with --quick)",
                    lambda t, d: [
                        str(t.cli),
                        "budget",
                        scenario(t, SCENARIO),
                        "--no-progress",
                        "--out",
                        str(d / "b"),
                    ],
                    ok_codes=(0, 1),  # 1: an axis fails the scenario's requirement (the example's do)
                ),
                Case(
                    "engine run of the budget's scenario",
                    f"run --engine core {SCENARIO}, its own loop, recorded",
                    lambda t, d: run_argv(t, d, SCENARIO, "--engine", "core"),
                ),
            ]
        )
    ]
