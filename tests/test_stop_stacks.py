"""A node process that does not end soon after its stop signal writes its threads' stacks to its
stderr before its runner's grace runs out (the next hang on a stop names where it waits)."""

from __future__ import annotations

import subprocess
import sys

from gimbal_common.ros.process import STACKS_AFTER_STOP_S

from gimbal_ws.common.process import INTERRUPT_GRACE_S, STOP_GRACE_S

CODE = """
import os, signal, sys, time
from gimbal_common.ros.process import StopFlag
stop = StopFlag({arg})
stop.install()
os.kill(os.getpid(), signal.SIGINT)
def waiting_after_the_stop_signal():
    time.sleep(1.0)
waiting_after_the_stop_signal()
print("signalled", stop.signalled == signal.SIGINT)
"""


def _run(arg: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", CODE.format(arg=arg)], capture_output=True, text=True, timeout=60
    )


def test_a_stop_that_outlasts_its_bound_writes_the_stacks() -> None:
    out = _run("stacks_after_s=0.3")
    assert out.returncode == 0 and "signalled True" in out.stdout, out.stderr
    assert "waiting_after_the_stop_signal" in out.stderr and "Timeout" in out.stderr


def test_without_a_bound_nothing_is_written() -> None:
    out = _run("")
    assert out.returncode == 0 and "signalled True" in out.stdout
    assert "waiting_after_the_stop_signal" not in out.stderr


def test_the_bound_ends_before_the_runners_grace() -> None:
    assert min(INTERRUPT_GRACE_S, STOP_GRACE_S) > STACKS_AFTER_STOP_S
