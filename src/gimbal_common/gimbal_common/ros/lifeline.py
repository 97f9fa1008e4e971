"""A process started by the runner ends with it, however the runner dies (SIGKILL included).

The runner starts each node in a session of its own (so that a terminal's Ctrl-C reaches only the
runner, which then stops its nodes in order) and puts its own pid in ``GIMBAL_PARENT_PID``. At start
the node asks the kernel to send it SIGTERM when its parent dies (``PR_SET_PDEATHSIG``, Linux) and
checks that the parent is still the runner (it may have died before the request was made); the spin
loop also checks the parent every ``CHECK_PERIOD_S`` (a re-parented node stops itself), for
platforms without prctl. SIGTERM is the ordinary clean stop: the recorder finalizes what it has.

A node started by hand (no ``GIMBAL_PARENT_PID``) is not tied to anything.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import os
import signal

PARENT_ENV = "GIMBAL_PARENT_PID"
CHECK_PERIOD_S = 0.5
_PR_SET_PDEATHSIG = 1


@functools.cache
def _libc() -> ctypes.CDLL:
    """The C library, found once a process: ``find_library`` runs ``ldconfig -p`` (~4 ms), and a
    fork server's children inherit what it found."""
    return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)


def _set_parent_death_signal(signum: int) -> bool:
    """``prctl(PR_SET_PDEATHSIG, signum)``; False where unavailable (not Linux)."""
    try:
        return _libc().prctl(_PR_SET_PDEATHSIG, int(signum), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


class Lifeline:
    """The tie to the runner: ``parent`` is its pid (None when started by hand)."""

    def __init__(self, parent: int | None) -> None:
        self.parent = parent

    @property
    def tied(self) -> bool:
        return self.parent is not None

    def parent_gone(self) -> bool:
        """True once this process has been re-parented (its runner is dead)."""
        return self.parent is not None and os.getppid() != self.parent


def tie_to_parent(signum: int = signal.SIGTERM, environ: dict[str, str] | None = None) -> Lifeline:
    """Tie this process to the runner named in ``GIMBAL_PARENT_PID`` (if any): ``signum`` on the
    runner's death; if it is already dead, ``signum`` now (the process's handler then stops it)."""
    value = (os.environ if environ is None else environ).get(PARENT_ENV, "")
    try:
        parent = int(value) if value else None
    except ValueError:
        parent = None
    line = Lifeline(parent)
    if parent is not None:
        _set_parent_death_signal(signum)
        if line.parent_gone():
            os.kill(os.getpid(), signum)
    return line


def child_env(env: dict[str, str]) -> dict[str, str]:
    """``env`` for a process this one starts and owns: tied to this process (``tie_to_parent``)."""
    out = dict(env)
    out[PARENT_ENV] = str(os.getpid())
    return out
