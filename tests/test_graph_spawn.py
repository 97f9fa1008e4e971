"""How the runner starts a multi-process graph: forked from one pre-imported server
(``gimbal_ws.graph.spawner``, the default on Linux) or each executable afresh (``spawn="exec"``). Either
way each node is a process of its own, in a session of its own, and nothing outlives the run."""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import textwrap
import time
from pathlib import Path

import pytest
from run_procs import children_of, kill_all

from gimbal_common import protocol
from gimbal_ws.graph.runner import run_graph
from gimbal_ws.graph.spawner import Spawner, serving, shared
from gimbal_ws.rundata.runconfig import from_scenario
from gimbal_ws.scenario.loader import load_scenario

REPO = Path(__file__).resolve().parents[1]


def _stat(pid: int) -> tuple[int, int]:
    """(parent pid, session id) of a live process."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(fields[1]), int(fields[3])


def _config(duration: float = 0.3):
    config = from_scenario(load_scenario(REPO / "scenarios" / "test1_S3.yaml"), "cascade")
    config.duration = duration
    return config


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("spawn", ["fork", "exec"])
def test_each_node_is_a_process_of_its_own_and_none_outlives_the_run(ros_domain, tmp_path, spawn):
    config = _config()
    seen: dict[int, tuple[int, int]] = {}

    def progress(_k: int, _n: int) -> None:
        if not seen:
            for pid in children_of(os.getpid()):
                with contextlib.suppress(OSError):
                    seen[pid] = _stat(pid)

    result = run_graph(config, tmp_path, spawn=spawn, progress=progress)
    left = children_of(os.getpid())
    kill_all(left)
    assert not left, f"left running after the run: {left}"
    assert result.exit_codes == dict.fromkeys(("recorder", *config.node_parameters()), 0)
    assert all(result.recorded[t] == n for t, n in result.sent.items())  # the runner checks it too
    assert all(sid == pid for pid, (_, sid) in seen.items()), seen  # each in a session of its own
    if spawn == "fork":  # children of the one server, which is the runner's child
        (server,) = (pid for pid, (ppid, _) in seen.items() if ppid == os.getpid())
        nodes = {pid: st for pid, st in seen.items() if pid != server}
        assert all(ppid == server for ppid, _ in nodes.values()), seen
        assert (tmp_path / "logs" / config.run_name / "spawner.log").is_file()
    else:
        nodes = seen
        assert all(ppid == os.getpid() for ppid, _ in nodes.values()), seen
    assert len(nodes) == 1 + len(config.node_parameters()), seen  # the recorder and every node


def _script(tmp_path: Path, name: str, body: str) -> list[str]:
    path = tmp_path / name
    path.write_text(f"#!{sys.executable}\n" + textwrap.dedent(body))
    path.chmod(0o755)
    return [str(path)]


@pytest.mark.slow
def test_spawner_runs_each_command_reports_and_stops_what_is_left_at_close(tmp_path):
    reporter = _script(tmp_path, "reporter.py", """
        import os, sys
        from gimbal_common import protocol
        protocol.emit(protocol.Done(7, 0.5))
        print("argv", sys.argv[1:], "env", os.environ["SPAWN_TEST"])
        sys.exit(3)
    """)  # fmt: skip
    sleeper = _script(tmp_path, "sleeper.py", """
        import time
        time.sleep(120)
    """)  # fmt: skip
    server = Spawner(tmp_path / "spawner.log")
    env = {**os.environ, "SPAWN_TEST": "yes"}
    try:
        rep, rep_reports = server.spawn("reporter", [*reporter, "a", "b"], env, tmp_path / "reporter.log")
        shell, shell_reports = server.spawn("shell", ["/bin/sh", "-c", "exit 4"], env, tmp_path / "shell.log")
        sleep, sleep_reports = server.spawn("sleeper", sleeper, env, tmp_path / "sleeper.log")
        assert list(rep_reports.reports()) == [protocol.Done(7, 0.5)]  # until the reporter exits
        assert rep.wait(60.0) == 3
        assert "argv ['a', 'b'] env yes" in (tmp_path / "reporter.log").read_text()
        assert shell.wait(60.0) == 4  # not Python: executed
        deadline = time.monotonic() + 30.0  # the child's first act is a session of its own
        while (sleep.pid is None or _stat(sleep.pid)[1] != sleep.pid) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert sleep.pid is not None and _stat(sleep.pid)[1] == sleep.pid
        assert sleep.poll() is None
        assert server.close(10.0) == 0  # the server stops what is left, then exits
        assert sleep.wait(1.0) == -signal.SIGTERM
    finally:
        server.terminate()
        server.close(10.0)
        for reports in (rep_reports, shell_reports, sleep_reports):
            reports.started()


@pytest.mark.slow
def test_a_signal_before_the_fork_reaches_the_child(tmp_path):
    sleeper = _script(tmp_path, "sleeper.py", """
        import time
        time.sleep(120)
    """)  # fmt: skip
    server = Spawner(tmp_path / "spawner.log")
    try:
        child, reports = server.spawn("sleeper", sleeper, dict(os.environ), tmp_path / "sleeper.log")
        child.send_signal(signal.SIGTERM)  # the server is still importing: delivered once forked
        assert child.wait(60.0) == -signal.SIGTERM
        reports.started()
    finally:
        server.close(10.0)


@pytest.mark.slow
def test_a_sigint_as_the_child_is_forked_is_not_lost(tmp_path):
    # The runner's SIGINT to a run stopped at start-up reaches each child as soon as the server has
    # forked it, before the child has replaced the server's SIG_IGN with its own handlers: the
    # server holds it blocked across the fork (without, every one of these children ran on).
    sleeper = _script(tmp_path, "sleeper.py", """
        import time
        time.sleep(120)
    """)  # fmt: skip
    server = Spawner(tmp_path / "spawner.log")
    spawned = []
    try:
        for i in range(6):
            child, reports = server.spawn(f"s{i}", sleeper, dict(os.environ), tmp_path / f"s{i}.log")
            child.send_signal(signal.SIGINT)
            spawned.append((child, reports))
        deadline = time.monotonic() + 60.0
        codes = []
        for child, _ in spawned:
            with contextlib.suppress(Exception):
                child.wait(max(0.0, deadline - time.monotonic()))
            codes.append(child.poll())
        assert codes == [-signal.SIGINT] * len(spawned)  # ended by it, no traceback
        logs = [tmp_path / f"s{i}.log" for i in range(len(spawned))]
        assert not [log.read_text() for log in logs if log.exists() and log.read_text()]
    finally:
        server.close(10.0)
        for _, reports in spawned:
            reports.started()


@pytest.mark.ros
@pytest.mark.slow
def test_runs_of_one_command_share_one_server_and_leave_nothing(ros_domain, tmp_path):
    config = _config(0.2)
    parents: list[int] = []

    def progress(_k: int, _n: int) -> None:
        if len(parents) < runs_done[0] + 1:
            for pid in children_of(os.getpid()):
                with contextlib.suppress(OSError):
                    parents.append(_stat(pid)[0])

    runs_done = [0]
    with serving(tmp_path / "spawner.log") as server:
        assert server is not None and shared() is server
        for i, composed in enumerate((True, False)):
            result = run_graph(config, tmp_path / f"run{i}", composed=composed, progress=progress)
            runs_done[0] += 1
            assert set(result.exit_codes.values()) == {0}
            assert not (tmp_path / f"run{i}" / "logs" / config.run_name / "spawner.log").exists()
        server_pid = server.popen.pid
    assert shared() is None
    left = children_of(os.getpid())
    kill_all(left)
    assert not left, f"left running after the command: {left}"
    assert parents and set(parents) <= {server_pid, os.getpid()}, parents


_BUILD_AFTER_WARM = """
import json, sys
from gimbal_ws.graph import spawner
spawner.warm()
import gimbal_ws.graph.composed as composed
from gimbal_common import params
from gimbal_common.ros import process
from gimbal_ws.recording import msgdefs
cached = (params._type_hints, msgdefs.msg_text, msgdefs.full_definition, msgdefs.type_hash,
          msgdefs.first_field_is_stamp)
misses = lambda: {f.__qualname__: f.cache_info().misses for f in cached}
before, missed = set(sys.modules), misses()

def spin_nodes(nodes, executor, stop, before_finish=None):  # built: report instead of stepping
    print(json.dumps({"nodes": sorted(n.get_name() for n in nodes),
                      "imported": sorted(set(sys.modules) - before),
                      "computed": {k: n - missed[k] for k, n in misses().items() if n != missed[k]}}),
          flush=True)
    return 0

process.spin_nodes = spin_nodes
sys.exit(composed.main(["--params-dir", sys.argv[1], "--out", sys.argv[2]]))
"""


@pytest.mark.ros
def test_after_the_servers_warm_up_a_forked_graph_imports_nothing_to_build(ros_domain, tmp_path):
    """What a node does alike in every run is done once in the fork server (spawner.warm): building
    the whole composed graph after it imports no module, resolves no params class's types and
    reads no message definition."""
    import json
    import subprocess

    from gimbal_ws.graph.launch import write_params
    from gimbal_ws.graph.parameters import run_parameters

    config = _config()
    (tmp_path / "params").mkdir()
    for name, p in run_parameters(config, "lockstep", 5.0, "events", recorded=False).items():
        write_params(tmp_path / "params" / f"{name}.yaml", name, p)
    argv = [sys.executable, "-c", _BUILD_AFTER_WARM, str(tmp_path / "params"), str(tmp_path / "bag")]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=120, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-2000:]
    built = json.loads(proc.stdout.strip().splitlines()[-1])
    assert built["nodes"] == sorted(config.node_parameters())
    assert built["imported"] == []
    assert built["computed"] == {}


GRAPH_STARTS = [(True, "fork"), (False, "fork"), (False, "exec")]


@pytest.mark.ros
@pytest.mark.parametrize(("composed", "spawn"), GRAPH_STARTS, ids=["composed", "fork", "exec"])
def test_a_gimbal_ws_in_the_working_directory_is_not_what_the_nodes_run(
    ros_domain, tmp_path, monkeypatch, composed, spawn
):
    """A run started where a directory holds a ``gimbal_ws`` of its own (another checkout): every
    process of the run imports the installed one, as the command does (``python -P -m``)."""
    marker = tmp_path / "fake_imported"
    (tmp_path / "gimbal_ws").mkdir()
    fake = f"open({str(marker)!r}, 'a').close()\nraise SystemExit(3)\n"
    (tmp_path / "gimbal_ws" / "__init__.py").write_text(fake)
    monkeypatch.chdir(tmp_path)
    result = run_graph(_config(0.1), tmp_path / "out", composed=composed, spawn=spawn)
    assert set(result.exit_codes.values()) == {0}
    assert not marker.exists(), "a process of the run imported the working directory's gimbal_ws"
