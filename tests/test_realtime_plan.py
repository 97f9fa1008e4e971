"""What a real-time command runs on this machine's CPUs (gimbal_ws.graph.realtime_plan): never more
graphs at once than the CPUs hold by default, the composed graph where one process per node does
not fit, and one line that says what was chosen."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest
import yaml

from gimbal_ws.commands import options as opt
from gimbal_ws.commands.run import graph_and_jobs
from gimbal_ws.graph.parameters import realtime_priority
from gimbal_ws.graph.pinning import cores_needed, cpu_plan
from gimbal_ws.graph.realtime_plan import plan_realtime
from gimbal_ws.live.up import COMPOSED, plan_graph

REPO = Path(__file__).resolve().parents[1]
NAMES = ["recorder", "plant", "base_motion", "gyro", "controller"]


def test_one_process_per_node_needs_more_cpus_than_its_smallest_cpu_plan():
    need = cores_needed(composed=False)
    assert cpu_plan(NAMES, 0, list(range(need))) != {}  # pinned on that many
    assert cpu_plan(NAMES, 0, [0]) == {}  # the plan's smallest split is 2 CPUs ...
    assert need > 2  # ... on which it did not hold real time (docs/realtime.md)
    assert cores_needed(composed=True) == 2


@pytest.mark.parametrize(
    ("composed", "jobs", "cpus", "runs_composed", "runs_jobs", "said"),
    [
        (None, None, 2, True, 1, "2 graphs one after the other (each needs 2 CPUs, 2 here)"),
        (None, None, 4, False, 1, "2 graphs one after the other (each needs 3 CPUs, 4 here)"),
        (None, None, 6, False, 2, "one process per node (6 CPUs here; --composed"),
        (None, None, 1, True, 1, "the composed graph (1 CPU here, one process per node needs 3"),
        (True, None, 4, True, 2, "the composed graph (as asked)"),
        (True, None, 1, True, 1, "2 graphs one after the other (each needs 2 CPUs, 1 here)"),
        (False, None, 1, False, 1, "one process per node (as asked); 2 graphs one after the other"),
        (False, 2, 2, False, 2, "--jobs 2 runs 2 graphs at once, more than 2 CPUs hold (3 each)"),
    ],
)
def test_the_default_never_runs_more_real_time_graphs_than_the_cpus_hold(
    composed, jobs, cpus, runs_composed, runs_jobs, said
):
    plan = plan_realtime(composed, jobs, n_runs=2, cpus=cpus)
    assert (plan.composed, plan.jobs) == (runs_composed, runs_jobs)
    assert said in plan.line and plan.line.startswith("real time: ") and "\n" not in plan.line, plan.line
    if jobs is None:
        assert plan.jobs * cores_needed(plan.composed) <= max(cpus, cores_needed(plan.composed))


def test_a_fitting_run_says_only_which_graph():
    plan = plan_realtime(None, None, n_runs=2, cpus=6)
    assert "graphs" not in plan.line and ";" not in plan.line.split(")")[-1], plan.line


def _args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    opt.add_engine(p)
    opt.add_mode(p)
    opt.add_jobs(p, realtime=True)
    opt.add_graph_kind(p)
    return p.parse_args(argv)


def test_run_decides_in_real_time_only_and_says_so_in_one_line(capsys, monkeypatch):
    monkeypatch.setattr("gimbal_ws.graph.realtime_plan.cpu_count", lambda: 1)
    assert graph_and_jobs(_args(["--mode", "realtime"]), 2) == (True, 1)
    assert capsys.readouterr().out.count("\n") == 1
    assert graph_and_jobs(_args(["--mode", "realtime", "--process-per-node"]), 2) == (False, 1)
    capsys.readouterr()
    assert graph_and_jobs(_args([]), 2) == (False, None)  # lockstep: as asked, said nothing
    assert graph_and_jobs(_args(["--composed", "--jobs", "3"]), 2) == (True, 3)
    assert capsys.readouterr().out == ""
    with pytest.raises(SystemExit):
        _args(["--composed", "--process-per-node"])


@pytest.mark.parametrize("scenario", [None, REPO / "scenarios" / "test1_S1.yaml"])
def test_up_in_real_time_on_too_few_cpus_runs_the_composed_graph_and_says_so(tmp_path, monkeypatch, scenario):
    monkeypatch.setattr("gimbal_ws.graph.pinning.cpu_count", lambda: 1)
    graph = plan_graph(scenario, None, "realtime", tmp_path, recorded=False, composed=None)
    assert list(graph.commands) == [COMPOSED] and graph.plant_process == COMPOSED
    assert "real time: the composed graph (1 CPU here" in graph.said[0]
    lockstep = plan_graph(scenario, None, "lockstep", tmp_path / "l", recorded=False, composed=None)
    assert COMPOSED not in lockstep.commands and not any("real time" in s for s in lockstep.said)
    monkeypatch.setattr("gimbal_ws.graph.pinning.cpu_count", lambda: 3)
    graph = plan_graph(scenario, None, "realtime", tmp_path / "3", recorded=False, composed=None)
    assert "plant" in graph.commands and "one process per node (3 CPUs here" in graph.said[0]


@pytest.mark.parametrize("scenario", [None, REPO / "scenarios" / "test1_S1.yaml"])
def test_up_s_composed_graph_in_real_time_runs_at_the_runner_s_priority(tmp_path, scenario):
    """``up``'s composed real-time graph asks for SCHED_FIFO as the runner's does (at normal priority
    a loaded machine made its plant take 7.7 s for 3 s); one process per node and lockstep do not."""

    def priorities(run_dir: Path, mode: str, composed: bool) -> set[int]:
        graph = plan_graph(scenario, None, mode, run_dir, recorded=True, composed=composed)
        if scenario is None:  # the nodes' own parameter files, and --set for every node
            argv = [a for command in graph.commands.values() for a in command]
            return {int(a.split(":=")[1]) for a in argv if a.startswith("realtime_priority:=")}
        files = sorted((run_dir / "params").glob("*.yaml"))  # what each node is given
        assert len(files) == 4
        return {
            int(
                next(iter(yaml.safe_load(f.read_text()).values()))["ros__parameters"].get(
                    "realtime_priority", 0
                )
            )
            for f in files
        }

    assert priorities(tmp_path / "c", "realtime", True) == {realtime_priority()} and realtime_priority() > 0
    assert priorities(tmp_path / "p", "realtime", False) <= {0}
    assert priorities(tmp_path / "l", "lockstep", True) <= {0}
