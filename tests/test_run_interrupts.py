"""SIGINT/SIGTERM to `gimbal-ws run`/`paper` stop every node within 2 s, finalize every recording,
print the summary and exit 130/143; a second signal leaves no process behind either; a runner that
dies (SIGKILL) takes its nodes with it within 2 s and the recorder finalizes what it has."""

from __future__ import annotations

import os
import signal
import time

import pytest
from run_procs import (
    assert_finalized,
    assert_stopped,
    children_of,
    kill_all,
    long_scenario,
    start_runner,
    time_stop,
    wait_stepping,
)

pytestmark = [pytest.mark.ros, pytest.mark.slow]
RUN = "long_S3__cascade"


def _start(tmp_path, composed: bool, extra: tuple[str, ...] = (), min_step: int = 0):
    scenario = long_scenario(tmp_path)
    args = ["run", str(scenario), "--out", str(tmp_path / "out"), "--no-progress", *extra]
    if composed:
        args.append("--composed")
    proc = start_runner(args, tmp_path)
    log = tmp_path / "out" / "logs" / RUN / ("composed.log" if composed else "plant.log")
    try:
        wait_stepping(log, proc=proc, min_step=min_step)
    except BaseException:
        kill_all(children_of(proc.pid))
        proc.kill()
        raise
    assert children_of(proc.pid), "the runner's nodes carry its pid (lifeline)"
    return proc


@pytest.mark.parametrize(
    ("composed", "signum", "code"),
    [(False, signal.SIGINT, 130), (True, signal.SIGTERM, 143)],
    ids=["multiprocess-SIGINT", "composed-SIGTERM"],
)
def test_signal_stops_every_node_finalizes_and_prints_the_summary(tmp_path, composed, signum, code):
    proc = _start(tmp_path, composed)
    os.kill(proc.pid, signum)
    out, _ = assert_stopped(proc, code, signum=signum)
    assert "INTERRUPTED" in out and RUN in out, out  # the summary table of what ran
    counts = assert_finalized(tmp_path / "out" / RUN)
    assert counts.get("/gimbal/los_rate", 0) > 10


def test_second_signal_hurries_and_leaves_nothing(tmp_path):
    proc = _start(tmp_path, composed=False)
    os.kill(proc.pid, signal.SIGINT)
    time.sleep(0.05)
    os.kill(proc.pid, signal.SIGINT)
    out, _ = assert_stopped(proc, 130)
    assert "INTERRUPTED" in out


@pytest.mark.parametrize("composed", [False, True], ids=["multiprocess", "composed"])
def test_killed_runner_takes_its_nodes_with_it(tmp_path, composed):
    # Killed once the plant is 1000 steps in (its first progress report may come at step 6 on a
    # loaded machine), so the recorder has had messages to finalize.
    proc = _start(tmp_path, composed, min_step=1000)
    pids = children_of(proc.pid)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=5)
    timing = time_stop(proc.pid, 2.0)  # from the runner's death: 2 s of the nodes' own stop path
    kill_all(timing.left)
    assert not timing.left, f"orphans of {pids}: {timing.left}; {timing}"
    counts = assert_finalized(tmp_path / "out" / RUN)  # the recorder finalized what it had
    assert counts.get("/gimbal/los_rate", 0) > 10


def test_paper_interrupted_prints_the_summary_and_exits_130(tmp_path):
    proc = start_runner(
        ["paper", "--out", str(tmp_path / "paper"), "--only", "test1_S1", "--duration", "30",
         "--composed", "--jobs", "1", "--no-progress"],
        tmp_path,
    )  # fmt: skip
    try:
        wait_stepping(tmp_path / "paper" / "logs" / "test1_S1__traditional" / "composed.log", proc=proc)
    except BaseException:
        kill_all(children_of(proc.pid))
        proc.kill()
        raise
    os.kill(proc.pid, signal.SIGINT)
    out, _ = assert_stopped(proc, 130)
    assert "test1_S1__traditional" in out and "INTERRUPTED" in out
    assert "test1_S1__cascade" in out and "not started" in out
    assert_finalized(tmp_path / "paper" / "test1_S1__traditional")


@pytest.mark.parametrize("composed", [False, True], ids=["multiprocess", "composed"])
def test_an_earlier_runs_expected_counts_do_not_hold_an_interrupted_stop(ros_domain, tmp_path, composed):
    # The log directory of a run whose bag was removed still holds its expected counts: the run
    # interrupted here must not drain for them (past the runner's grace, until its SIGKILL).
    from gimbal_ws.common.errors import RunInterrupted
    from gimbal_ws.common.interrupt import RunStop
    from gimbal_ws.graph.handover import RecorderHandover
    from gimbal_ws.graph.runner import run_graph
    from gimbal_ws.rundata.runconfig import from_scenario
    from gimbal_ws.scenario.loader import load_scenario

    config = from_scenario(load_scenario(long_scenario(tmp_path)), "cascade")
    log_dir = tmp_path / "out" / "logs" / config.run_name
    log_dir.mkdir(parents=True)
    RecorderHandover(log_dir).write(False, {"/gimbal/los_rate": 10**6}, config.duration, None)
    stop = RunStop(said=None)

    def progress(k: int, _n: int) -> None:
        if k >= 100:
            stop.request(signal.SIGINT)

    with pytest.raises(RunInterrupted):
        run_graph(config, tmp_path / "out", composed=composed, progress=progress, stop=stop)
    counts = assert_finalized(tmp_path / "out" / config.run_name)
    assert counts.get("/gimbal/los_rate", 0) >= 100


@pytest.mark.parametrize("composed", [False, True], ids=["multiprocess", "composed"])
def test_a_recorder_the_machine_does_not_run_for_a_while_still_closes_its_bag(ros_domain, tmp_path, composed):
    # The process that records is stopped (SIGSTOP: a loaded machine that does not schedule it) as
    # the run is interrupted, and resumed 6 s later, past every node's INTERRUPT_GRACE_S: the
    # runner waits for it on its own, longer bound, and its bag is finalized.
    import threading
    from pathlib import Path

    from gimbal_ws.common.errors import RunInterrupted
    from gimbal_ws.common.interrupt import RunStop
    from gimbal_ws.common.process import INTERRUPT_GRACE_S
    from gimbal_ws.graph.runner import run_graph
    from gimbal_ws.rundata.runconfig import from_scenario
    from gimbal_ws.scenario.loader import load_scenario

    config = from_scenario(load_scenario(long_scenario(tmp_path)), "cascade")
    module = "gimbal_ws.graph.composed" if composed else "gimbal_ws.recording.recorder_node"
    stop = RunStop(said=None)
    resumed: list[threading.Timer] = []

    def progress(k: int, _n: int) -> None:
        if k < 100 or stop.requested.is_set():
            return
        (pid,) = [p for p in children_of(os.getpid()) if module in Path(f"/proc/{p}/cmdline").read_text()]
        os.kill(pid, signal.SIGSTOP)
        resumed.append(threading.Timer(INTERRUPT_GRACE_S + 1.0, os.kill, (pid, signal.SIGCONT)))
        resumed[0].start()
        stop.request(signal.SIGINT)

    try:
        with pytest.raises(RunInterrupted):
            run_graph(config, tmp_path / "out", composed=composed, progress=progress, stop=stop, spawn="exec")
    finally:
        for timer in resumed:
            timer.join()
    assert resumed, "the run was not interrupted"
    counts = assert_finalized(tmp_path / "out" / config.run_name)
    assert counts.get("/gimbal/los_rate", 0) >= 100
