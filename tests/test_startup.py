"""gimbal_ws.common.startup: numpy's BLAS on one thread in the command's process only, and the
collector paused and frozen only in a command's own process (each case in a fresh interpreter)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

_NUMPY = """
import json, os
from gimbal_ws.common import startup
startup.import_numpy()
print(json.dumps({"threads": len(os.listdir("/proc/self/task")),
                  "env": os.environ.get("OPENBLAS_NUM_THREADS")}))
"""

_LOADING = """
import gc, json
from gimbal_ws.common import startup
if COMMAND:
    startup.command_process()
before = gc.get_freeze_count()
with startup.loading():
    paused = not gc.isenabled()
    import numpy
after = gc.get_freeze_count()
built_by_the_run = [[i] for i in range(1000)]
startup.exiting()
print(json.dumps({"paused": paused, "frozen": after - before, "enabled": gc.isenabled(),
                  "at_exit": gc.get_freeze_count() - after}))
"""


def _run(code: str, env: dict[str, str]) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True, timeout=60
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS")}
    env.pop("OMP_NUM_THREADS", None)
    return {**env, **extra}


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="counts threads in /proc")
def test_numpy_imported_with_one_blas_thread_and_the_environment_restored():
    got = _run(_NUMPY, _env())
    assert got == {"threads": 1, "env": None}


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="OpenBLAS starts one thread per core")
def test_a_thread_count_the_user_set_is_kept():
    got = _run(_NUMPY, _env(OPENBLAS_NUM_THREADS="2"))
    assert got == {"threads": 2, "env": "2"}


def test_the_collector_paused_and_frozen_only_in_a_commands_process():
    command = _run("COMMAND = True\n" + _LOADING, _env())
    assert command["paused"] and command["enabled"]
    assert command["frozen"] > 10_000 and command["at_exit"] >= 1000  # numpy's, the run's
    caller = _run("COMMAND = False\n" + _LOADING, _env())
    assert caller == {"paused": False, "frozen": 0, "enabled": True, "at_exit": 0}


_DONE = """
import atexit, sys, threading
from gimbal_ws.common import startup
if COMMAND:
    startup.command_process()
if LEAVE:
    startup.leave_when_done()
atexit.register(lambda: print("exit handler"))
if THREAD:
    stop = threading.Event()
    threading.Thread(target=stop.wait, args=(5,)).start()
print("before")  # left in stdout's buffer (a pipe)
startup.done(3)
print("returned")
if THREAD:
    stop.set()
"""


def _done(command: bool, leave: bool, thread: bool = False) -> tuple[int, list[str]]:
    head = f"COMMAND, LEAVE, THREAD = {command}, {leave}, {thread}\n"
    out = subprocess.run(
        [sys.executable, "-c", head + _DONE], env=_env(), capture_output=True, text=True, timeout=60
    )
    return out.returncode, out.stdout.splitlines()


def test_a_command_that_asked_to_leave_ends_at_done_with_its_code_and_its_exit_handlers_run():
    assert _done(command=True, leave=True) == (3, ["before", "exit handler"])


def test_done_leaves_every_other_process_and_one_with_a_thread_alive_as_it_was():
    as_python = (0, ["before", "returned", "exit handler"])
    assert _done(command=True, leave=False) == as_python
    assert _done(command=False, leave=True) == as_python
    assert _done(command=True, leave=True, thread=True) == as_python
