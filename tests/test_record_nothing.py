"""gimbal-ws record where nothing publishes (a wrong ROS domain, no graph up): the bag is still
finalized, but the command says that nothing came, per topic asked, and exits 1."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from gimbal_ws.graph.isolation import isolated_env

BIN = Path(sys.executable).parent


def test_a_recording_of_nothing_says_so_and_exits_1(ros_domain: int, tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    argv = [str(BIN / "gimbal-ws"), "record", "-o", str(bag), "/gimbal/los_rate"]
    proc = subprocess.Popen(
        argv, env=isolated_env(ros_domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
    )  # fmt: skip
    try:
        assert proc.stdout is not None
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and "recording to" not in proc.stdout.readline():
            pass
        time.sleep(1.0)
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
    assert proc.returncode == 1, err
    assert f"/gimbal/los_rate: no message came (no publisher of it in ROS domain {ros_domain}?)" in err
    assert f"gimbal-ws record: nothing recorded: no message came in ROS domain {ros_domain}" in err
    assert f"bag: {bag}" in out and (bag / "metadata.yaml").is_file()
    assert "Traceback" not in err
