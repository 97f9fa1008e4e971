"""The ROS libraries' loader path only for a verb that loads them.

The venv's ros_wheels_bootstrapper (a ``.pth`` file) re-executes every Python started without
``_ROS_WHEELS_BOOTSTRAP_COMPLETE``, once, with ``LD_LIBRARY_PATH`` naming the ROS wheels' libraries
(the loader reads it only at a process's start): a second interpreter start, 0.3 s of a by-hand
verb's 0.8 s at load 5 on the 2-core machine (bench/verb_phases.py). A verb that the graph daemon
answers loads no ROS library, so it does not need that path; nor does ``run --engine core`` or
``paper --engine core`` (the in-process engine: numba, numpy, the MCAP writer, never rclpy;
tests/test_cli_imports.py checks that such runs import no rclpy), the verbs of NO_ROS_VERBS
(``validate``, reading a recording, the linear analysis: checked the same way) or any ``--help``
(the parser imports only the standard library: tests/test_cli_imports.py). ``defer_at_startup`` (run
by the venv's ``gimbal_ws_ros_libraries.pth``, which Python reads before the bootstrapper's: the
Makefile writes it) lets the bootstrapper pass over such a verb; ``ensure()`` (before the verb's
first import of rclpy, when no daemon answered) has the bootstrapper re-execute it then, exactly as
it would have at the start: nothing was printed yet, argv and environment are the same.
"""

from __future__ import annotations

import os
import sys

GUARD = "_ROS_WHEELS_BOOTSTRAP_COMPLETE"  # ros_wheels_bootstrapper's: set, it does nothing
DEFERRED = "GIMBAL_WS_ROS_LIBRARIES_DEFERRED"  # set here when the guard was set on its behalf
ASKING_VERBS = ("topic", "node", "param")  # the verbs the graph daemon answers
# verbs that never load a ROS library: a scenario's check, a recording's reading (MCAP, CSV, plots,
# Allan deviation) and the linear analysis (tests/test_cli_imports.py runs each)
NO_ROS_VERBS = ("validate", "inspect", "export", "plot", "allan", "analyze")


def in_process_engine(words: list[str]) -> bool:
    """Whether ``words`` (a command line after ``gimbal-ws``) is ``run ... --engine core`` or ``paper
    ... --engine core`` (spelled ``--engine core`` or ``--engine=core``): runs that load no ROS
    library."""
    verb = next((w for w in words if not w.startswith("-")), None)
    if verb not in ("run", "paper"):
        return False
    pairs = zip(words, [*words[1:], ""], strict=True)
    return any(w == "--engine=core" or (w == "--engine" and nxt == "core") for w, nxt in pairs)


def should_defer(argv: list[str], env: dict[str, str], daemon_socket_exists) -> bool:
    """Whether ``argv`` (``sys.orig_argv``) is a ``gimbal-ws`` command that may load no ROS library:
    a help, ``run``/``paper --engine core``, a verb of NO_ROS_VERBS, or a verb that will ask a
    daemon."""
    if env.get(GUARD) or len(argv) < 3 or os.path.basename(argv[1]) != "gimbal-ws":
        return False
    if "-h" in argv[2:] or "--help" in argv[2:] or in_process_engine(argv[2:]):
        return True
    words = [w for w in argv[2:] if not w.startswith("-")]
    if words and words[0] in NO_ROS_VERBS:
        return True
    if not words or words[0] not in ASKING_VERBS or "--no-daemon" in argv:
        return False
    from gimbal_ws.live.daemon_link import NO_DAEMON_ENV

    return not env.get(NO_DAEMON_ENV) and daemon_socket_exists()


def defer_at_startup() -> None:
    """In the venv's ``.pth``, before ros_wheels_bootstrapper's: never raises."""
    try:
        argv = list(getattr(sys, "orig_argv", []))

        def socket_exists() -> bool:
            from gimbal_ws.live.daemon_link import socket_path

            return socket_path().exists()

        if should_defer(argv, dict(os.environ), socket_exists):
            import importlib.util

            if importlib.util.find_spec("ros_wheels_bootstrapper") is None:
                return  # nothing to defer
            os.environ[GUARD] = "1"
            os.environ[DEFERRED] = "1"
    except Exception:  # noqa: BLE001, S110 - whatever happens, Python starts as it would without it
        pass


def ensure() -> None:
    """Before importing rclpy: if the bootstrapper's re-exec was deferred, do it now (this process
    is replaced; it starts again from the top with the loader path set)."""
    if not os.environ.pop(DEFERRED, None):
        return
    os.environ.pop(GUARD, None)
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    sys.modules.pop("ros_wheels_bootstrapper", None)
    import ros_wheels_bootstrapper  # noqa: F401 - its import re-executes the interpreter

    raise RuntimeError("ros_wheels_bootstrapper did not re-execute the interpreter")
