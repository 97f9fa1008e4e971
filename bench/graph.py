"""graph: ``gimbal-ws run`` through the ROS 2 node graph in lockstep, composed (every node in one
process) and one process per node, 20 s of test1_S3 (cascade) as the speed targets are stated;
whole command. Figures: the stepping's real-time factor the command prints (``step_rtf``), the whole
command's (``run_rtf``: simulated seconds per wall second of the process, start-up and recording
included), and the CPU time of one composed step (``cpu_per_step_us``): the CPU time of the 20 s
composed run less that of a 0.1 s one (start-up and shutdown), per step between them."""

from __future__ import annotations

from .commands import run_argv, step_rtf
from .harness import Case, Group, Sample

CONTROL_RATE_HZ = 1000  # test1_S3's control rate: steps per simulated second
SHORT_S = 0.1  # the composed run that is start-up and shutdown only
COMPOSED, SHORT, PER_NODE = "graph run composed", "graph run composed 0.1 s", "graph run per node"


def groups(quick: bool) -> list[Group]:
    long_s = 1.0 if quick else 20.0

    def run(duration_s: float, *extra: str):
        common = ("--loop", "cascade", "--set", f"duration={duration_s:g} s")
        return lambda t, d: run_argv(t, d, "test1_S3", *common, *extra)

    def derived(got: dict[str, Sample]) -> dict[str, dict[str, float]]:
        steps = round((long_s - SHORT_S) * CONTROL_RATE_HZ)
        cpu = (got[COMPOSED].cpu_s - got[SHORT].cpu_s) / steps
        return {
            COMPOSED: {"run_rtf": long_s / got[COMPOSED].wall_s, "cpu_per_step_us": cpu * 1e6},
            PER_NODE: {"run_rtf": long_s / got[PER_NODE].wall_s},
        }

    what = f"test1_S3, cascade, {long_s:g} s"
    cases = [
        Case(COMPOSED, f"{what}, composed", run(long_s, "--composed"), figures=step_rtf),
        Case(SHORT, f"test1_S3, cascade, {SHORT_S:g} s, composed", run(SHORT_S, "--composed")),
        Case(PER_NODE, f"{what}, one process per node", run(long_s), figures=step_rtf),
    ]
    return [Group(cases, derived=derived)]
