"""How the runner starts a multi-process graph: forked from one pre-imported server
(``gimbal_ws.spawner``, the default on Linux) or each executable afresh (``spawn="exec"``). Either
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
from gimbal_ws.graph import run_graph
from gimbal_ws.runconfig import from_scenario
from gimbal_ws.scenario.loader import load_scenario
from gimbal_ws.spawner import ChildSpec, Spawner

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
        assert (tmp_path / "logs" / config.run_name / "spawner.json").is_file()
    else:
        nodes = seen
        assert all(ppid == os.getpid() for ppid, _ in nodes.values()), seen
    assert len(nodes) == 1 + len(config.node_parameters()), seen  # the recorder and every node


def _script(tmp_path: Path, name: str, body: str) -> list[str]:
    path = tmp_path / name
    path.write_text(f"#!{sys.executable}\n" + textwrap.dedent(body))
    path.chmod(0o755)
    return [str(path)]


def _wait(handle, timeout: float = 60.0) -> int:
    return handle.wait(timeout)


@pytest.mark.slow
def test_spawner_runs_each_command_reports_and_passes_sigterm_on(tmp_path):
    reporter = _script(tmp_path, "reporter.py", """
        import sys
        from gimbal_common import protocol
        protocol.emit(protocol.Done(7, 0.5))
        print("argv", sys.argv[1:])
        sys.exit(3)
    """)  # fmt: skip
    sleeper = _script(tmp_path, "sleeper.py", """
        import time
        time.sleep(120)
    """)  # fmt: skip
    specs = [
        ChildSpec("reporter", [*reporter, "a", "b"], tmp_path / "reporter.log", protocol.Channel()),
        ChildSpec("shell", ["/bin/sh", "-c", "exit 4"], tmp_path / "shell.log", protocol.Channel()),
        ChildSpec("sleeper", sleeper, tmp_path / "sleeper.log", protocol.Channel()),
    ]
    spawner = Spawner(dict(os.environ), tmp_path)
    try:
        handles = spawner.start(specs)
        reports = list(specs[0].reports.reports())  # until the reporter exits
        assert reports == [protocol.Done(7, 0.5)]
        assert _wait(handles["reporter"]) == 3
        assert "argv ['a', 'b']" in (tmp_path / "reporter.log").read_text()
        assert _wait(handles["shell"]) == 4  # not Python: executed
        sleeper_pid = handles["sleeper"].pid
        assert sleeper_pid is not None
        deadline = time.monotonic() + 30.0  # the child's first act is a session of its own
        while _stat(sleeper_pid)[1] != sleeper_pid and time.monotonic() < deadline:
            time.sleep(0.02)
        assert _stat(sleeper_pid)[1] == sleeper_pid
        assert handles["sleeper"].poll() is None
        spawner.terminate()  # the server passes SIGTERM on and exits once its children are gone
        assert _wait(handles["sleeper"], 10.0) == -signal.SIGTERM
        assert spawner.close(10.0) == 0
    finally:
        spawner.terminate()
        spawner.close(10.0)
        for spec in specs:
            spec.reports.started()
