"""A study on a real Dask cluster (a `dask scheduler` and two `dask worker` processes on localhost)
gives the same table as the in-process run."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from study_files import small_study, write_study

from gimbal_ws.study.execute import run_study
from gimbal_ws.study.spec import load_study

BIN = Path(sys.executable).parent

STUDY = small_study(
    "dask_mc",
    seed=5,
    samples=6,
    settings=("loop: cascade",),
    vary=("plant.motor.azimuth.torque_constant: {uniform: {low: 0.8, high: 0.9}}",),
)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(args: list[str], log: Path) -> subprocess.Popen:
    return subprocess.Popen(
        args, stdout=log.open("wb"), stderr=subprocess.STDOUT, start_new_session=True, cwd=log.parent
    )


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in reversed(procs):
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    deadline = time.monotonic() + 15
    for p in reversed(procs):
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=5)


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_study_on_a_dask_cluster_equals_the_local_run(tmp_path: Path) -> None:
    from distributed import Client

    study = load_study(write_study(tmp_path, STUDY))
    local = run_study(study, tmp_path / "local", workers=1)

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs: list[subprocess.Popen] = []
    try:
        procs.append(_start([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                             "--no-dashboard"], tmp_path / "scheduler.log"))  # fmt: skip
        for i in range(2):
            worker = [str(BIN / "dask"), "worker", address, "--nthreads", "1", "--nworkers", "1"]
            procs.append(_start([*worker, "--no-dashboard", "--name", f"w{i}"], tmp_path / f"worker{i}.log"))
        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
            assert len(client.scheduler_info()["workers"]) == 2
        remote = run_study(study, tmp_path / "remote", scheduler=address)
    finally:
        _stop(procs)
    assert all(p.poll() is not None for p in procs)
    pd.testing.assert_frame_equal(remote, local)
    assert (remote["status"] == "ok").all() and len(remote) == 6


@pytest.mark.slow
def test_local_cluster_of_two_workers_equals_in_process(tmp_path: Path) -> None:
    study = load_study(write_study(tmp_path, STUDY.replace("samples: 6", "samples: 3")))
    pd.testing.assert_frame_equal(
        run_study(study, tmp_path / "two", workers=2), run_study(study, tmp_path / "one", workers=1)
    )


@pytest.mark.slow
def test_a_study_on_two_workers_equals_its_runs_done_one_at_a_time(tmp_path: Path) -> None:
    """Chunked on a local cluster (workers that keep their scenario, parameter and table caches
    across runs) or each run alone in this process (what ``--only INDEX`` does): the same rows."""
    from gimbal_ws.study.execute import columns, evaluate

    study = load_study(write_study(tmp_path, STUDY.replace("samples: 6", "samples: 5")))
    together = run_study(study, tmp_path / "two", workers=2)
    alone = pd.DataFrame(
        [row for i in range(study.n_runs) for row in evaluate(study, i)], columns=columns(study)
    )
    pd.testing.assert_frame_equal(together, alone, check_exact=True)


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_local_cluster_has_a_worker_in_this_process_and_offloads_to_the_others() -> None:
    """dask_client(here=True): one worker is a thread of this process (its tasks see this process's
    id), the others are processes; ``elsewhere`` runs on one of those, also what it was given
    before that process joined; nothing of the cluster outlives the context."""
    import threading

    from gimbal_ws.study.cluster import HERE, dask_client, elsewhere

    threads = set(threading.enumerate())
    with dask_client(2, None, here=True) as client:
        offload = elsewhere(client, local=True)
        early = offload(os.getpid)  # the worker process is still starting
        client.wait_for_workers(2, timeout=120)
        names = {w["name"]: a for a, w in client.scheduler_info()["workers"].items()}
        assert set(names) == {HERE, 0}
        assert client.submit(os.getpid, workers=[names[HERE]], pure=False).result() == os.getpid()
        assert early() == offload(os.getpid)() != os.getpid()
    deadline = time.monotonic() + 10
    while set(threading.enumerate()) - threads and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not {t for t in set(threading.enumerate()) - threads if not t.daemon}


def test_offload_runs_here_while_no_worker_process_has_joined() -> None:
    from gimbal_ws.study.cluster import HERE, elsewhere

    class OnlyHere:  # a client whose cluster has only this process's worker so far
        def scheduler_info(self) -> dict:
            return {"workers": {"tcp://127.0.0.1:1": {"name": HERE}}}

    assert elsewhere(OnlyHere(), local=False)(os.getpid)() == os.getpid()


def test_offload_is_done_here_when_the_worker_process_never_joined() -> None:
    """A local cluster's offload is queued for its worker process; if that process has not joined
    when the result is asked for (every run was done here), the result is computed here."""
    from gimbal_ws.study.cluster import HERE, elsewhere

    class Queued:
        cancelled = False

        def cancel(self) -> None:
            self.cancelled = True

        def result(self) -> int:
            raise AssertionError("waited for a worker that never joined")

    class OnlyHere:
        queued = Queued()

        def scheduler_info(self) -> dict:
            return {"workers": {"tcp://127.0.0.1:1": {"name": HERE, "resources": {}}}}

        def submit(self, fn, *args, **kwargs) -> Queued:
            return self.queued

    client = OnlyHere()
    assert elsewhere(client, local=True)(os.getpid)() == os.getpid()
    assert client.queued.cancelled


def test_workers_import_the_installed_code_not_a_package_in_the_working_directory(tmp_path: Path) -> None:
    """A study started where a directory holds a ``gimbal_ws`` of its own (another checkout):
    the workers' fork server imports the installed one, as the command does."""
    fake = tmp_path / "gimbal_ws"
    fake.mkdir()
    marker = tmp_path / "fake_imported"
    (fake / "__init__.py").write_text(f"open({str(marker)!r}, 'w').close()\nraise SystemExit(3)\n")
    study = write_study(tmp_path, STUDY.replace("samples: 6", "samples: 4"))
    argv = [str(BIN / "gimbal-ws"), "study", str(study), "--workers", "2", "--no-progress"]
    argv += ["--out", str(tmp_path / "out")]
    out = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stderr
    assert not marker.exists(), "a worker imported the working directory's gimbal_ws"
    assert "Nanny failed" not in out.stderr, out.stderr[-2000:]


def test_the_fork_server_leaves_without_the_interpreters_teardown() -> None:
    """What the local workers are forked from ends at once when its command has gone (the
    interpreter's teardown of numba, Dask and scipy ran on after the command had ended): an exit
    handler registered before its preload's, as the teardown's own are, is never reached."""
    code = "import atexit; atexit.register(print, 'teardown'); import gimbal_ws.study.worker_start"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "teardown" not in out.stdout
