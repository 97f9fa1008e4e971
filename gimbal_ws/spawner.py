"""A pre-imported fork server for the graph's node processes (one process per node, started fast).

Each node process of a multi-process run spent about a second of CPU importing rclpy, numpy, the
message packages and its own package before it did anything (bench/startup.py; four to five of them
on two cores made start-up several seconds). The runner instead starts one server process,
``python -m gimbal_ws.spawner PLAN.json``, which imports everything any node of the graph needs
once (``PRELOAD``: the composed module imports every node class and the recorder), then forks one
child per node and runs in it exactly the command the runner would have executed (``argv``: a
node's console script, or ``python -m module ...``). The fork happens before anything calls
``rclpy.init``: the server has no DDS participant, no Python thread (checked; with one the child
executes ``argv`` afresh instead) and no native thread that is not fork-aware (``_ForkHooks``), so
each child is an ordinary, separate OS process that creates its own rclpy context, participant and
threads, in a session of its own, tied to the server.

How the children end: the runner signals each child directly (its pid, which the server reports)
and learns its exit code from the server, which reaps every child and exits 0 once they are all
gone. SIGTERM to the server (the runner's kill, or the runner's death: ``PR_SET_PDEATHSIG``) is
passed on to every child, and what is still alive ``KILL_AFTER_S`` later gets SIGKILL, after which
the server exits: nothing outlives it. A child tied to the server stops itself if the server dies
(``gimbal_common.ros.lifeline``). Nothing changes for the node executables: ``ros2 run`` and the
console scripts start them as before, and this module is only the runner's way to start the same
commands.

The server reports to the runner, one line each on a pipe of its own: ``SPAWNED name pid`` and
``EXITED name code`` (``code`` as ``subprocess.Popen.returncode``: negative for a signal).
"""

from __future__ import annotations

import contextlib
import gc
import json
import os
import runpy
import signal
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from gimbal_common.ros.lifeline import PARENT_ENV, child_env, tie_to_parent
from gimbal_common.ros.typesupport import skip_generator

from gimbal_common import protocol

PRELOAD = ("gimbal_ws.composed",)  # imports every node class of the graph and the recorder node
# The C type support every node loads as it is built (its first publisher or service of a type),
# loaded once here: the graph's topics (gimbal_common.ros.ports) and what rclpy's Node itself
# creates (parameter events, parameter and type-description services, the ready handshake).
NODE_TYPES = (
    "rcl_interfaces/msg/ParameterEvent",
    "rcl_interfaces/srv/DescribeParameters",
    "rcl_interfaces/srv/GetParameterTypes",
    "rcl_interfaces/srv/GetParameters",
    "rcl_interfaces/srv/ListParameters",
    "rcl_interfaces/srv/SetParameters",
    "rcl_interfaces/srv/SetParametersAtomically",
    "type_description_interfaces/srv/GetTypeDescription",
)
KILL_AFTER_S = 5.0  # after a SIGTERM to the server: SIGKILL for the children still alive
PID_WAIT_S = 2.0  # a signal to a child not yet forked waits this long for it, then stops the server
_SPAWNED, _EXITED = "SPAWNED", "EXITED"


def fork_available() -> bool:
    return hasattr(os, "fork") and sys.platform.startswith("linux")


# ------------------------------------------------------------------------------------- the server


def _run_argv(argv: Sequence[str]) -> int:
    """Run ``argv`` in this (forked) process as its exec would: ``python -m module args`` or a Python
    script with its arguments; anything else is executed. Returns the exit code, if it returns."""
    if len(argv) >= 3 and argv[1] == "-m" and Path(argv[0]).name.startswith("python"):
        sys.argv = [argv[2], *argv[3:]]
        runpy.run_module(argv[2], run_name="__main__", alter_sys=True)
        return 0
    script = Path(argv[0])
    with contextlib.suppress(OSError):
        with script.open("rb") as f:
            first = f.readline(200)
        if first.startswith(b"#!") and b"python" in first:
            sys.argv = list(argv)
            runpy.run_path(str(script), run_name="__main__")
            return 0
    os.execv(argv[0], list(argv))  # not Python: as the runner would have started it
    return 127


def _child(spec: dict, own_fds: Sequence[int], execute: bool) -> None:
    """In the forked child: become the node's process and run its command; never returns."""
    code = 1
    try:
        os.setsid()  # a session of its own, as the runner's direct starts (Ctrl-C reaches the runner)
        for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGALRM, signal.SIGCHLD):
            signal.signal(signum, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.pthread_sigmask(signal.SIG_SETMASK, set())
        if spec.get("cpus"):
            with contextlib.suppress(OSError):
                os.sched_setaffinity(0, spec["cpus"])
        log = os.open(spec["log"], os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(log)
        os.close(null)
        for fd in own_fds:  # the server's pipe and the other children's report pipes
            if fd != spec["report_fd"]:
                with contextlib.suppress(OSError):
                    os.close(fd)
        parent = str(os.getppid())
        os.environ[protocol.FD_ENV] = f"{spec['report_fd']}:{parent}"
        os.environ[PARENT_ENV] = parent  # tied to the server (gimbal_common.ros.lifeline)
        argv = spec["argv"]
        if execute:
            os.execv(argv[0], argv)
        code = _run_argv(argv)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BaseException:  # noqa: BLE001  (the child must end here, whatever happened)
        traceback.print_exc()
        code = 1
    finally:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(code)


class _ForkHooks:
    """What ``liblttng-ust-fork.so`` would do around ``fork()``: rcl links LTTng-UST (ros2_tracing),
    whose two listener threads are already running once rclpy is imported. Its
    ``ust_before_fork``/``ust_after_fork_parent``/``ust_after_fork_child`` take its locks across the
    fork and start the child's own listeners, so a forked node registers with a tracing session
    like an executed one. The only other native thread after the imports is OpenBLAS's pool (numpy),
    which handles fork itself (``pthread_atfork``). Without LTTng-UST loaded: nothing to do."""

    def __init__(self) -> None:
        import ctypes

        self._lib = None
        self._mask = ctypes.create_string_buffer(128)  # a sigset_t (glibc: 1024 bits)
        path = next((p for p in _mapped_libraries() if "liblttng-ust-" in Path(p).name
                     and "tracepoint" not in Path(p).name), None)  # fmt: skip
        if path is not None:
            with contextlib.suppress(OSError, AttributeError):
                lib = ctypes.CDLL(path)
                lib.ust_before_fork, lib.ust_after_fork_parent, lib.ust_after_fork_child  # noqa: B018
                self._lib = lib

    def before(self) -> None:
        if self._lib is not None:
            self._lib.ust_before_fork(self._mask)

    def after(self, child: bool) -> None:
        if self._lib is not None:
            (self._lib.ust_after_fork_child if child else self._lib.ust_after_fork_parent)(self._mask)


def _mapped_libraries() -> list[str]:
    try:
        with open("/proc/self/maps") as f:
            return sorted({line.split()[-1] for line in f if ".so" in line and "/" in line})
    except OSError:
        return []


def _load_type_support() -> None:
    """Load the type support of every message and service type a node of the graph creates."""
    import importlib

    from gimbal_common.ros import ports
    from rclpy.type_support import check_is_valid_msg_type, check_is_valid_srv_type

    for name in sorted({t.type for t in ports.TOPICS.values()} | set(NODE_TYPES)):
        package, kind, type_name = name.split("/")
        cls = getattr(importlib.import_module(f"{package}.{kind}"), type_name)
        (check_is_valid_srv_type if kind == "srv" else check_is_valid_msg_type)(cls)


def serve(plan: dict) -> int:
    """The server: preload, fork every child of ``plan``, reap them, report; exit 0 when all are gone."""
    control = os.fdopen(plan["control_fd"], "w", buffering=1, encoding="utf-8")
    children: dict[int, str] = {}
    stopping: list[float] = []

    def report(kind: str, name: str, value: int) -> None:
        with contextlib.suppress(OSError, ValueError):
            control.write(f"{kind} {name} {value}\n")

    def on_term(_signum: int, _frame: object) -> None:
        if not stopping:
            stopping.append(time.monotonic())
            signal.alarm(int(KILL_AFTER_S))
        for pid in list(children):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pid, signal.SIGTERM)

    def on_alarm(_signum: int, _frame: object) -> None:
        for pid in list(children):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pid, signal.SIGKILL)

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the runner stops the children, not the server
    signal.signal(signal.SIGTERM, on_term)
    signal.signal(signal.SIGALRM, on_alarm)
    tie_to_parent(signal.SIGTERM)  # the runner's death: SIGTERM, passed on to every child
    if plan.get("cpus"):
        with contextlib.suppress(OSError):
            os.sched_setaffinity(0, plan["cpus"])
    skip_generator()  # as every node does before its first type support (gimbal_common.ros.typesupport)
    for module in plan.get("preload", PRELOAD):
        __import__(module)
    _load_type_support()
    # A Python thread started by an import (none is, today) could hold any lock at the fork: the
    # children then execute their commands afresh instead.
    execute = threading.active_count() > 1
    if execute:
        print(f"spawner: threads {threading.enumerate()} after the imports; children exec", flush=True)
    hooks = _ForkHooks()
    gc.freeze()  # the imported objects stay shared with the children (copy-on-write)
    for i, spec in enumerate(plan["children"]):
        if stopping:
            break
        sys.stdout.flush()
        sys.stderr.flush()
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM, signal.SIGALRM})
        hooks.before()
        pid = os.fork()
        hooks.after(child=pid == 0)
        if pid == 0:  # the server's pipe and the report pipes of the children still to come
            _child(spec, [plan["control_fd"], *(s["report_fd"] for s in plan["children"][i:])], execute)
        children[pid] = spec["name"]
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        os.close(spec["report_fd"])  # the child's own: its reader sees the end when the child ends
        report(_SPAWNED, spec["name"], pid)
    for spec in plan["children"][len(children) :]:  # stopped before forking them: never started
        with contextlib.suppress(OSError):
            os.close(spec["report_fd"])
        report(_EXITED, spec["name"], -signal.SIGTERM)
    while children:
        try:
            pid, status = os.waitpid(-1, 0)
        except ChildProcessError:
            break
        name = children.pop(pid, None)
        if name is not None:
            report(_EXITED, name, os.waitstatus_to_exitcode(status))
    signal.alarm(0)
    return 0


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m gimbal_ws.spawner PLAN.json", file=sys.stderr)
        return 2
    return serve(json.loads(Path(args[0]).read_text()))


# ------------------------------------------------------------------------------ the runner's side


class ForkedProcess:
    """A child of the server, as much of ``subprocess.Popen`` as the runner uses: ``pid``, ``args``,
    ``returncode``, ``poll()``, ``wait(timeout)``, ``send_signal(signum)`` (to its process group)."""

    def __init__(self, name: str, argv: list[str], spawner: Spawner) -> None:
        self.name = name
        self.args = argv
        self.returncode: int | None = None
        self._pid: int | None = None
        self._spawned = threading.Event()
        self._exited = threading.Event()
        self._spawner = spawner

    @property
    def pid(self) -> int | None:
        return self._pid

    def poll(self) -> int | None:
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if not self._exited.wait(timeout):
            raise subprocess.TimeoutExpired(self.args, timeout or 0.0)
        return self.returncode  # type: ignore[return-value]

    def send_signal(self, signum: int) -> None:
        if self.returncode is not None:
            return
        if not self._spawned.wait(PID_WAIT_S) and self.returncode is None:
            self._spawner.terminate()  # not forked yet: stop the server, which then forks nobody
            return
        if self.returncode is None and self._pid is not None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self._pid, signum)

    def _set_pid(self, pid: int) -> None:
        self._pid = pid
        self._spawned.set()

    def _set_exit(self, code: int) -> None:
        if self.returncode is None:
            self.returncode = code
        self._spawned.set()
        self._exited.set()


@dataclass
class ChildSpec:
    name: str
    argv: list[str]
    log: Path
    reports: protocol.Channel
    cpus: set[int] = field(default_factory=set)


class Spawner:
    """The runner's handle on one server: ``start(children)`` starts it (their report channels'
    write ends go to it), returns a ``ForkedProcess`` per child; ``close()`` waits for the server
    to exit (it does once its children are gone), killing it after ``timeout``. The server's
    output goes to ``log_dir/spawner.log``, its plan to ``log_dir/spawner.json``."""

    def __init__(self, env: dict[str, str], log_dir: Path, cpus: set[int] | None = None) -> None:
        self.env, self.cpus = env, cpus
        self.log_path, self.plan_file = log_dir / "spawner.log", log_dir / "spawner.json"
        self.popen: subprocess.Popen | None = None
        self.children: dict[str, ForkedProcess] = {}
        self._thread: threading.Thread | None = None

    def start(self, children: Sequence[ChildSpec]) -> dict[str, ForkedProcess]:
        control = protocol.Channel()
        plan = {
            "control_fd": control.write_fd,
            "cpus": sorted(self.cpus or ()),
            "preload": list(PRELOAD),
            "children": [
                {"name": c.name, "argv": c.argv, "log": str(c.log), "report_fd": c.reports.write_fd,
                 "cpus": sorted(c.cpus)}
                for c in children
            ],
        }  # fmt: skip
        self.plan_file.write_text(json.dumps(plan, indent=1))
        self.children = {c.name: ForkedProcess(c.name, c.argv, self) for c in children}
        with open(self.log_path, "w") as log:
            try:
                self.popen = subprocess.Popen(
                    [sys.executable, "-m", "gimbal_ws.spawner", str(self.plan_file)],
                    env=child_env(self.env),  # tied to the runner: it ends when the runner dies
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    stdin=subprocess.DEVNULL,
                    pass_fds=(control.write_fd, *(c.reports.write_fd for c in children)),
                    start_new_session=True,
                )
            finally:
                control.started()
                for c in children:
                    c.reports.started()
        self._thread = threading.Thread(target=self._follow, args=(control,), daemon=True)
        self._thread.start()
        return self.children

    def _follow(self, control: protocol.Channel) -> None:
        for line in control.lines():
            kind, _, rest = line.strip().partition(" ")
            name, _, value = rest.partition(" ")
            child = self.children.get(name)
            if child is None or not value.lstrip("-").isdigit():
                continue
            if kind == _SPAWNED:
                child._set_pid(int(value))
            elif kind == _EXITED:
                child._set_exit(int(value))
        # The server is gone: a child it did not report never ran or is lost with it.
        code = self.popen.wait() if self.popen is not None else -signal.SIGKILL
        for child in self.children.values():
            child._set_exit(code if code < 0 else -signal.SIGKILL)

    def terminate(self) -> None:
        if self.popen is not None and self.popen.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                self.popen.send_signal(signal.SIGTERM)

    def close(self, timeout: float = KILL_AFTER_S + 2.0) -> int | None:
        """Wait for the server to exit; SIGTERM then SIGKILL it if it does not within ``timeout``."""
        if self.popen is None:
            return None
        try:
            code = self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.terminate()
            try:
                code = self.popen.wait(timeout=KILL_AFTER_S + 1.0)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                code = self.popen.wait()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        return code


if __name__ == "__main__":
    from gimbal_common.ros.runtime import exit_process

    from gimbal_ws import spawner  # the module proper (not this __main__ copy) serves

    exit_process(spawner.main())  # without the teardown of every imported module (~0.2 s)
