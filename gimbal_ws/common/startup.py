"""What a command's start costs beyond its imports, and how it is kept small.

- numpy's OpenBLAS starts a thread per core at load that spins for a while before it sleeps: ~0.09 s
  of CPU on the 2-core machine for every process that imports numpy, taken from the command's own
  threads (the recording's compression) and from whatever else runs. gimbal-ws's arrays are small
  (3x3 matrices, traces of a few thousand samples), which OpenBLAS computes on the calling thread
  anyway, so one thread changes no result (the recordings and metrics are compared bit for bit).
  ``import_numpy`` imports it so, unless the user set OpenBLAS's threads; the environment is
  restored after the import, so the processes the command starts (nodes, workers) start as they
  would have.
- The garbage collector walks every container a command's imports build (classes, functions,
  pydantic's models and schemas, numpy's tables: ~46,000 objects) again and again as they are
  built, ~0.04 s of an engine run, and once more in the interpreter's finalization (0.08-0.2 s of
  its exit). All of it lives until the process ends. The command's own process (``cli.main`` as the
  console script: ``command_process``) therefore pauses the collector while it loads
  (``loading``), then freezes what was built (``gc.freeze``: never walked again; what the run
  builds afterwards is collected as always), and, having loaded so, freezes everything again
  before it exits (``exiting``; a verb that does not use ``loading`` exits as before). A caller of
  ``cli.main(words)`` (a test) is left as it is.
"""

from __future__ import annotations

import atexit
import contextlib
import gc
import os
import sys
import threading
from collections.abc import Iterator

# what OpenBLAS reads for its thread count at load, in its order
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")

_command = False  # this process is a gimbal-ws command (command_process), not a caller of cli.main
_loaded = False  # the command loaded through ``loading``
_leave = False  # the verb's work ends when it returns (``leave_when_done``)


@contextlib.contextmanager
def environment(name: str, value: str) -> Iterator[None]:
    """``os.environ[name]`` is ``value`` inside, and after as it was before (unset, or its value)."""
    before = os.environ.get(name)
    os.environ[name] = value
    try:
        yield
    finally:
        if before is None:
            del os.environ[name]
        else:
            os.environ[name] = before


def import_numpy() -> None:
    """Import numpy (a no-op once imported) with OpenBLAS on one thread unless the environment
    names a thread count (set empty: OpenBLAS's default)."""
    if "numpy" in sys.modules or any(os.environ.get(v) for v in THREAD_VARIABLES):
        import numpy  # noqa: F401

        return
    with environment(THREAD_VARIABLES[0], "1"):
        import numpy  # noqa: F401


def command_process() -> None:
    """This process is a gimbal-ws command: it ends when the verb returns (``cli.main``)."""
    global _command  # noqa: PLW0603 - one flag per process
    _command = True


@contextlib.contextmanager
def loading() -> Iterator[None]:
    """A command's imports and loading (its scenario, its parameters): in the command's own process,
    without the collector, and what they built frozen after (``gc.freeze``); elsewhere nothing."""
    global _loaded  # noqa: PLW0603
    if not _command or not gc.isenabled():
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        gc.enable()
        _loaded = True


def exiting() -> None:
    """Before the interpreter of a command that loaded through ``loading`` exits: every object
    alive frozen, so that the collections of the finalization do not walk them all again. Objects
    are still freed as the modules are cleared, and atexit handlers run."""
    if _loaded:
        gc.freeze()


def leave_when_done() -> None:
    """The verb's work ends when it returns (nothing of it runs or is written afterwards): its
    command's process then ends at once (``done``)."""
    global _leave  # noqa: PLW0603
    _leave = True


def done(code: int) -> None:
    """After the verb returned ``code``: in a command's own process whose verb asked to
    (``leave_when_done``) and where no other thread is alive, the exit handlers run and the process
    ends with ``code``, without the interpreter's teardown; otherwise nothing."""
    if not (_command and _leave) or threading.active_count() > 1:
        return
    from gimbal_common.process_exit import leave_now  # (the parser imports none of gimbal_common)

    atexit._run_exitfuncs()  # noqa: SLF001 - what the interpreter's exit runs first
    leave_now(code)
