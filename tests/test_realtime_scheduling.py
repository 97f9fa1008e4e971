"""Real-time scheduling (gimbal_common.ros.scheduling): which processes of a real-time run go to
SCHED_FIFO (the composed graph's one process; one process per node stays normal), the priority's
override and its one-line error, and the policy phrase the run reports."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from gimbal_ws.common.errors import UserError
from gimbal_ws.graph.parameters import PRIORITY_ENV, REALTIME_PRIORITY, realtime_priority, run_parameters
from gimbal_ws.rundata.runconfig import from_scenario
from gimbal_ws.scenario.loader import load_scenario

REPO = Path(__file__).resolve().parents[1]


def _config():
    return from_scenario(load_scenario(REPO / "scenarios" / "test1_S3.yaml"), "cascade")


def test_a_real_time_composed_run_puts_every_node_on_sched_fifo_and_nothing_else_does(monkeypatch):
    monkeypatch.delenv(PRIORITY_ENV, raising=False)
    composed = run_parameters(_config(), "realtime", 5.0, "events", recorded=False, composed=True)
    assert {p.get("realtime_priority") for p in composed.values()} == {REALTIME_PRIORITY}
    for mode, is_composed in (("realtime", False), ("lockstep", True), ("lockstep", False)):
        params = run_parameters(_config(), mode, 5.0, "events", recorded=True, composed=is_composed)
        assert all("realtime_priority" not in p for p in params.values()), (mode, is_composed)


@pytest.mark.parametrize(("text", "value"), [("", REALTIME_PRIORITY), ("0", 0), (" 20 ", 20), ("99", 99)])
def test_the_priority_comes_from_the_environment(monkeypatch, text, value):
    monkeypatch.setenv(PRIORITY_ENV, text)
    assert realtime_priority() == value


@pytest.mark.parametrize("text", ["100", "-1", "high", "5.5"])
def test_a_bad_priority_is_one_clear_line(monkeypatch, text):
    monkeypatch.setenv(PRIORITY_ENV, text)
    with pytest.raises(UserError, match=rf"^{PRIORITY_ENV}=.*expected an integer 0\.\.99"):
        realtime_priority()


_CHILD = """
import os, resource, sys
from gimbal_common.ros import scheduling
policy = scheduling.enter_realtime(int(sys.argv[1]))
print(policy)
if policy.startswith("SCHED_FIFO"):
    assert os.sched_getscheduler(0) == os.SCHED_FIFO
    soft, hard = resource.getrlimit(resource.RLIMIT_RTTIME)
    assert (soft, hard) == (scheduling.RT_SOFT_LIMIT_US, scheduling.RT_HARD_LIMIT_US), (soft, hard)
    while True:  # a runaway: SIGXCPU at the soft limit sends it back to the normal policy
        if os.sched_getscheduler(0) == os.SCHED_OTHER:
            print(scheduling.policy_now(policy))
            break
"""


def test_a_real_time_process_that_never_blocks_goes_back_to_normal_priority():
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, "10"], capture_output=True, text=True, timeout=30, env=dict(os.environ)
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    if lines[0].startswith("normal"):  # not permitted here: it says why
        assert "SCHED_FIFO 10 refused" in lines[0]
        pytest.skip(lines[0])
    assert lines == ["SCHED_FIFO 10", "SCHED_FIFO 10, then normal: a thread ran 0.5 s without blocking"]
    assert "back to normal priority" in proc.stderr


def test_priority_zero_leaves_the_process_alone():
    proc = subprocess.run([sys.executable, "-c", _CHILD, "0"], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0 and proc.stdout.strip() == "normal (realtime_priority 0)"


_BATCH_CHILD = """
import os, threading
from gimbal_common.ros import scheduling
names, ready, done = ["dds.shm.7411", "dds.ev.0", "worker"], threading.Barrier(4), threading.Event()
def run(name):
    with open(f"/proc/self/task/{threading.get_native_id()}/comm", "w") as f:
        f.write(name)
    ready.wait()
    done.wait()
threads = [threading.Thread(target=run, args=(n,)) for n in names]
for t in threads:
    t.start()
ready.wait()
print(scheduling.batch_middleware_threads())
for tid in sorted(os.listdir("/proc/self/task")):
    with open(f"/proc/self/task/{tid}/comm") as f:
        print(f.read().strip(), os.sched_getscheduler(int(tid)) == os.SCHED_BATCH)
done.set()
"""


@pytest.mark.skipif(not hasattr(os, "SCHED_BATCH"), reason="no SCHED_BATCH on this platform")
def test_lockstep_moves_only_the_middlewares_threads_to_sched_batch():
    proc = subprocess.run([sys.executable, "-c", _BATCH_CHILD], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0, proc.stderr
    moved, *threads = proc.stdout.splitlines()
    assert moved == "2"
    batch = {line.rsplit(" ", 1)[0] for line in threads if line.endswith(" True")}
    assert batch == {"dds.ev.0", "dds.shm.7411"} and len(threads) == 4  # the main thread and worker stay
