"""Leaving a process whose work is done without the interpreter's teardown of every imported module
(rclpy, numpy, matplotlib, scipy: ~0.2 s, 1 s on a loaded machine): stdio flushed, then
``os._exit``. No ROS here, so a process that never loads it (the paper's side process) leaves so too."""

from __future__ import annotations

import contextlib
import os
import sys


def leave_now(code: int) -> None:
    """Flush stdout and stderr and end the process with ``code`` at once."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):
            stream.flush()
    os._exit(code)
