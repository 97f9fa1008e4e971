"""A pre-imported fork server for the graph's node processes (one process per node, started fast).

Each node process of a multi-process run spent about a second of CPU importing rclpy, numpy, the
message packages and its own package before it did anything (bench/startup.py; four to five of them
on two cores made start-up several seconds). The runner instead starts one server process, ``python
-m gimbal_ws.graph.spawner --socket-fd FD`` (FD: its end of a socket pair with the runner), which
imports everything any node of the graph needs once (``PRELOAD``: the composed module imports every
node class and the recorder), then forks one child per node and runs in it exactly the command the
runner would have executed (``argv``: a node's console script, or ``python -m module ...``). The
fork happens before anything calls ``rclpy.init``: the server has no DDS participant, no Python
thread (checked; with one the child executes ``argv`` afresh instead) and no native thread that is
not fork-aware (``_ForkHooks``), so each child is an ordinary, separate OS process that creates its
own rclpy context, participant and threads, in a session of its own, tied to the server.

How the children end: the runner signals each child directly (its pid, which the server reports)
and learns its exit code from the server, which reaps every child. The server's life is its
socket's: when the runner closes its end (its run, or its command's batch of runs, is over:
``Spawner.close``) or dies, the server sends SIGTERM to every child still alive, SIGKILL
``KILL_AFTER_S`` later, and exits once they are all reaped; a SIGTERM to the server (its
``PR_SET_PDEATHSIG`` when the runner dies) does the same. A child tied to the server stops itself if
the server dies (``gimbal_common.ros.lifeline``). Nothing changes for the node executables:
``ros2 run`` and the console scripts start them as before, and this module is only the runner's
way to start the same commands.

Protocol, on a ``SOCK_SEQPACKET`` socket pair: the runner sends one request per child (JSON: id,
argv, environment, log file, CPUs; the write end of the child's report pipe passed along with it,
``SCM_RIGHTS``); the server answers ``SPAWNED id pid`` and ``EXITED id code`` (``code`` as
``subprocess.Popen.returncode``: negative for a signal).
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import json
import os
import runpy
import select
import signal
import socket
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Iterator, Sequence
from pathlib import Path

from gimbal_common.ros.lifeline import PARENT_ENV, tie_to_parent
from gimbal_common.ros.typesupport import skip_generator

from gimbal_common import protocol
from gimbal_ws.common import process
from gimbal_ws.common.process import SAFE_PATH, python_module

PRELOAD = (
    "gimbal_ws.graph.composed",  # imports every node class of the graph and the recorder node
    # What the nodes import only as they are built, before step 0 (each forked child did it anew,
    # a seventh of a composed child's CPU to its first step with the warm-up below): the noise
    # generators' numpy.random, the recorder's URDF and /tf, the publishers' serializer.
    "numpy.random",
    "gimbal_plant.urdf",
    "gimbal_ws.recording.tf",
    "rclpy.serialization",
)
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
_SPAWNED, _EXITED = "SPAWNED", "EXITED"
# The signals the server handles or ignores: held blocked across a fork (a signal that comes before
# the child has its own handlers is kept, not discarded), then reset to their defaults in the child.
_SERVER_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGALRM, signal.SIGCHLD)


def fork_available() -> bool:
    return hasattr(os, "fork") and sys.platform.startswith("linux")


# ------------------------------------------------------------------------------------- the server


def _run_argv(argv: Sequence[str]) -> int:
    """Run ``argv`` in this (forked) process as its exec would: ``python -m module args`` or a Python
    script with its arguments; anything else is executed. Returns the exit code, if it returns."""
    if Path(argv[0]).name.startswith("python"):
        words = list(argv[1:])
        if words[:1] == [SAFE_PATH]:  # python_module's: this server's path has no working directory
            words = words[1:]
        if len(words) >= 2 and words[0] == "-m":
            sys.argv = [words[1], *words[2:]]
            runpy.run_module(words[1], run_name="__main__", alter_sys=True)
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


def _child(request: dict, report_fd: int, own_fds: Sequence[int], execute: bool) -> None:
    """In the forked child: become the node's process and run its command; never returns."""
    code = 1
    try:
        os.setsid()  # a session of its own, as the runner's direct starts (Ctrl-C reaches the runner)
        signal.set_wakeup_fd(-1)
        for signum in _SERVER_SIGNALS:
            signal.signal(signum, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.pthread_sigmask(signal.SIG_SETMASK, set())  # a signal held since the fork comes now
        for fd in own_fds:  # the server's socket and wake-up pipe
            with contextlib.suppress(OSError):
                os.close(fd)
        if request.get("cpus"):
            with contextlib.suppress(OSError):
                os.sched_setaffinity(0, request["cpus"])
        log = os.open(request["log"], os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(log)
        os.close(null)
        if report_fd in (0, 1, 2):  # never: the server's own stdio is open; kept for safety
            report_fd = os.dup(report_fd)
        os.environ.clear()
        os.environ.update(request["env"])  # the run's environment (its ROS domain, ...)
        parent = str(os.getppid())
        os.environ[protocol.FD_ENV] = f"{report_fd}:{parent}"
        os.environ[PARENT_ENV] = parent  # tied to the server (gimbal_common.ros.lifeline)
        argv = request["argv"]
        if execute:
            os.execv(argv[0], argv)
        code = _run_argv(argv)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except KeyboardInterrupt:  # SIGINT before the command took it over: ended by it, as Python does
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGINT)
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


def warm(preload: Sequence[str] = PRELOAD) -> None:
    """Everything a node process does before its first step that is the same in every run: the
    imports (``preload``), the C type support of every type the graph uses, the software versions
    a recording's metadata holds, the schemas of every recorded topic (from the message packages'
    share directories), the params classes' resolved field types, the nodes' compiled kernels
    (loaded where built). Done once in the server, inherited by every child it forks."""
    import importlib

    from gimbal_common.params import resolve_type_hints
    from gimbal_common.ros import ports

    from gimbal_control import compiled as control_kernels
    from gimbal_plant import compiled as plant_kernels
    from gimbal_sensors import compiled as sensor_kernels
    from gimbal_ws.recording import msgdefs
    from gimbal_ws.recording.writer import software_versions

    skip_generator()  # as every node does before its first type support (gimbal_common.ros.typesupport)
    for module in preload:
        importlib.import_module(module)
    _load_type_support()
    software_versions()
    for type_name in {*ports.RECORDED.values(), *(t.type for t in ports.DERIVED.values())}:
        full = msgdefs.normalize_type(type_name)
        msgdefs.full_definition(full), msgdefs.type_hash(full), msgdefs.first_field_is_stamp(full)
    resolve_type_hints()
    for build in (plant_kernels, sensor_kernels, control_kernels):
        build.kernels()


def serve(sock_fd: int, cpus: Sequence[int] = (), preload: Sequence[str] = PRELOAD) -> int:
    """The server: preload, then fork a child for each request on the socket and report on it;
    reap the children. When the socket closes (the runner is done, or gone), SIGTERM to every child
    still alive, SIGKILL ``KILL_AFTER_S`` later; exit 0 once they are all reaped."""
    sock = socket.socket(fileno=sock_fd)
    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_r, False)
    os.set_blocking(wake_w, False)
    signal.set_wakeup_fd(wake_w)
    children: dict[int, str] = {}  # pid -> request id
    stopping: list[float] = []

    def report(kind: str, rid: str, value: int) -> None:
        with contextlib.suppress(OSError):
            sock.send(f"{kind} {rid} {value}".encode())

    def stop_children() -> None:
        if not stopping:
            stopping.append(time.monotonic())
            signal.alarm(int(KILL_AFTER_S))
        for pid in list(children):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGTERM)

    def on_alarm(_signum: int, _frame: object) -> None:
        for pid in list(children):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the runner stops the children, not the server

    def on_term(_signum: int, _frame: object) -> None:
        if not children:  # nothing to stop (e.g. still importing): nothing to wait for either
            os._exit(0)
        stop_children()

    signal.signal(signal.SIGTERM, on_term)
    signal.signal(signal.SIGALRM, on_alarm)
    signal.signal(signal.SIGCHLD, lambda _s, _f: None)  # wakes the select (set_wakeup_fd)
    tie_to_parent(signal.SIGTERM)  # the runner's death: SIGTERM, passed on to every child
    if cpus:
        with contextlib.suppress(OSError):
            os.sched_setaffinity(0, set(cpus))
    warm(preload)
    # A Python thread started by an import (none is, today) could hold any lock at the fork: the
    # children then execute their commands afresh instead.
    execute = threading.active_count() > 1
    if execute:
        print(f"spawner: threads {threading.enumerate()} after the imports; children exec", flush=True)
    hooks = _ForkHooks()
    gc.freeze()  # the imported objects stay shared with the children (copy-on-write)
    listening = True
    while listening or children:
        readable = select.select([sock, wake_r] if listening else [wake_r], [], [], 1.0)[0]
        if wake_r in readable:
            with contextlib.suppress(BlockingIOError):
                while os.read(wake_r, 512):
                    pass
        while children:
            try:
                pid, status = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                children.clear()
                break
            if pid == 0:
                break
            rid = children.pop(pid, None)
            if rid is not None:
                report(_EXITED, rid, os.waitstatus_to_exitcode(status))
        if listening and sock in readable:
            try:
                data, fds, _flags, _addr = socket.recv_fds(sock, 1 << 20, 4)
            except OSError:
                data, fds = b"", []
            if not data:  # the runner closed its end (done with us) or died: its children stop
                listening = False
                for fd in fds:
                    os.close(fd)
                if children:
                    stop_children()
                continue
            request = json.loads(data)
            if stopping or not fds:
                for fd in fds:
                    os.close(fd)
                report(_EXITED, request["id"], -signal.SIGTERM)
                continue
            sys.stdout.flush()
            sys.stderr.flush()
            # Blocked across the fork, so the child keeps what comes before it has its own
            # handlers: SIGINT is ignored here, and a blocked signal is held, not discarded (the
            # runner signals a child as soon as it knows its pid, e.g. a run stopped at start-up).
            blocked = signal.pthread_sigmask(signal.SIG_BLOCK, set(_SERVER_SIGNALS))
            hooks.before()
            pid = os.fork()
            hooks.after(child=pid == 0)
            if pid == 0:
                _child(request, fds[0], [sock.fileno(), wake_r, wake_w, *fds[1:]], execute)
            children[pid] = request["id"]
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
            for fd in fds:  # the child's own: its reader sees the end when the child ends
                os.close(fd)
            report(_SPAWNED, request["id"], pid)
    signal.alarm(0)
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description="the graph's fork server (started by gimbal_ws.graph.spawner.Spawner)"
    )
    p.add_argument("--socket-fd", type=int, required=True)
    p.add_argument("--cpus", default="", help="comma-separated CPUs for the server itself")
    a = p.parse_args(argv)
    return serve(a.socket_fd, [int(c) for c in a.cpus.split(",") if c])


# ------------------------------------------------------------------------------ the runner's side


class ForkedProcess:
    """A child of the server, as much of ``subprocess.Popen`` as the runner uses: ``pid``, ``args``,
    ``returncode``, ``poll()``, ``wait(timeout)``, ``send_signal(signum)``. A signal sent before the
    server has forked the child is delivered as soon as it has."""

    def __init__(self, rid: str, argv: list[str]) -> None:
        self.rid = rid
        self.args = argv
        self.returncode: int | None = None
        self.pid: int | None = None
        self._pending: int | None = None
        self._lock = threading.Lock()
        self._exited = threading.Event()

    def poll(self) -> int | None:
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if not self._exited.wait(timeout):
            raise subprocess.TimeoutExpired(self.args, timeout or 0.0)
        return self.returncode  # type: ignore[return-value]

    def send_signal(self, signum: int) -> None:
        with self._lock:
            if self.returncode is not None:
                return
            if self.pid is None:
                self._pending = signum
                return
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, signum)

    def _set_pid(self, pid: int) -> None:
        with self._lock:
            self.pid = pid
            if self._pending is not None and self.returncode is None:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, self._pending)

    def _set_exit(self, code: int) -> None:
        with self._lock:
            if self.returncode is None:
                self.returncode = code
        self._exited.set()


class Spawner:
    """The runner's handle on one fork server: started at once (it imports while the caller goes
    on), ``spawn(...)`` asks it for one child (any number, from any thread), ``close()`` ends it:
    the server then stops the children still alive and exits; it is killed if it has not after
    ``timeout``. Its output goes to ``log`` (None: this process's stdout and stderr). Owned by
    whoever made it: one run (``run_graph``
    without a server given) or a command's batch of runs (``serving()``)."""

    def __init__(
        self, log: Path | None = None, cpus: set[int] | None = None, env: dict[str, str] | None = None
    ) -> None:
        self._sock, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        self._lock = threading.Lock()
        self._children: dict[str, ForkedProcess] = {}
        self._next = 0
        argv = python_module("gimbal_ws.graph.spawner", "--socket-fd", str(theirs.fileno()))
        if cpus:
            argv += ["--cpus", ",".join(str(c) for c in sorted(cpus))]
        try:
            with contextlib.ExitStack() as files:
                out = files.enter_context(open(log, "w")) if log is not None else None  # noqa: SIM115
                # no log: this process's own output (the server prints only its failures)
                self.popen = process.start(
                    argv, os.environ if env is None else env, stdout=out, pass_fds=(theirs.fileno(),)
                )
        finally:
            theirs.close()
        self._thread = threading.Thread(target=self._follow, daemon=True)
        self._thread.start()

    def spawn(
        self, name: str, argv: list[str], env: dict[str, str], log: Path, cpus: set[int] | None = None
    ) -> tuple[ForkedProcess, protocol.Channel]:
        """A child running ``argv`` with ``env``, its output appended to ``log``, its reports on
        the returned channel (``gimbal_common.protocol``)."""
        reports = protocol.Channel()
        with self._lock:
            self._next += 1
            rid = f"{self._next}:{name}"
            child = self._children[rid] = ForkedProcess(rid, argv)
            request = {"id": rid, "argv": argv, "env": env, "log": str(log), "cpus": sorted(cpus or ())}
            try:
                socket.send_fds(self._sock, [json.dumps(request).encode()], [reports.write_fd])
            except OSError:  # the server is gone: the child never starts
                child._set_exit(self.popen.poll() or -signal.SIGKILL)
            finally:
                reports.started()
        return child, reports

    def _follow(self) -> None:
        while True:
            try:
                data = self._sock.recv(4096)
            except OSError:
                data = b""
            if not data:
                break
            kind, _, rest = data.decode(errors="replace").partition(" ")
            rid, _, value = rest.rpartition(" ")
            child = self._children.get(rid)
            if child is None or not value.lstrip("-").isdigit():
                continue
            if kind == _SPAWNED:
                child._set_pid(int(value))
            elif kind == _EXITED:
                child._set_exit(int(value))
        # The server is gone (its socket closed as it exits): a child it did not report never ran,
        # or is lost with it.
        try:
            code = self.popen.wait(timeout=KILL_AFTER_S + 2.0)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            code = self.popen.wait(timeout=process.REAP_S)
        for child in list(self._children.values()):
            child._set_exit(code if code < 0 else -signal.SIGKILL)

    def terminate(self) -> None:
        if self.popen.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                self.popen.send_signal(signal.SIGTERM)

    def close(self, timeout: float = KILL_AFTER_S + 2.0) -> int:
        """End the server (it stops any child still alive first) and wait for it, bounded. With
        every child it was asked for gone (the usual end, or none asked for: a command that failed
        before its first run), the server holds nothing: it is killed at once, mid-import maybe."""
        with self._lock:
            idle = all(c.returncode is not None for c in self._children.values())
        if idle:
            self.popen.kill()
        with contextlib.suppress(OSError):
            self._sock.shutdown(socket.SHUT_WR)
        try:
            code = self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            code = self.popen.wait(timeout=process.REAP_S)
        self._thread.join(timeout=2.0)
        self._sock.close()
        return code


_shared: list[Spawner] = []  # the server of the innermost ``serving()``


def shared() -> Spawner | None:
    """The server ``serving()`` holds for the runs of a command, if any."""
    return _shared[-1] if _shared else None


@contextlib.contextmanager
def serving(log: Path | None = None, cpus: set[int] | None = None) -> Iterator[Spawner | None]:
    """One server for every run started inside (``run_graph`` uses it instead of starting its own):
    it imports once for all of them; each run's node processes are still its own children, and
    end with their run. Closed on leaving (its children, if any are left, stopped). Where fork is
    not available: no server (None)."""
    if not fork_available():
        yield None
        return
    server = Spawner(log, cpus)
    _shared.append(server)
    try:
        yield server
    finally:
        _shared.remove(server)
        server.close()


if __name__ == "__main__":
    from gimbal_common.ros.process import exit_process

    from gimbal_ws.graph import spawner  # the module proper (not this __main__ copy) serves

    exit_process(spawner.main())  # without the teardown of every imported module (~0.2 s)
