"""``gimbal-ws up SCENARIO`` runs the scenario for its duration, then says so and stops the whole
graph, exit 0 (rather than keep the nodes up after the plant has stopped publishing: a live-looking
graph that publishes nothing), a verb started against it receives the plant's data, and its
recording carries a run's metadata. In real time it says how real time held (the runner's summary)
and exits 1 when the run was degraded, saying why in its last line (tests/test_up_verdict.py:
one degraded on purpose); in lockstep it says nothing of it."""

from __future__ import annotations

import json
import subprocess
import time

import pytest
import yaml
from test_live_by_hand import BIN, REPO, Up

from gimbal_ws.graph.isolation import isolated_env
from gimbal_ws.recording.reader import read_summary

pytestmark = [pytest.mark.ros, pytest.mark.slow]
DURATION_S = 10  # echo starts first and waits for the plant; this leaves its start-up seconds


@pytest.mark.parametrize(
    ("graph", "mode"),
    [(["--process-per-node"], "realtime"), (["--composed"], "realtime"), (["--composed"], "lockstep")],
    ids=["processes-realtime", "composed-realtime", "composed-lockstep"],
)
def test_up_ends_with_the_scenario_and_echo_receives_its_data(ros_domain: int, tmp_path, graph, mode) -> None:
    env = isolated_env(ros_domain)
    # Lockstep runs as fast as it can (a composed 10 s took ~2 s): longer, so that echo, which
    # nothing waits for, has found the graph before the end.
    duration = DURATION_S if mode == "realtime" else 6 * DURATION_S
    scenario = tmp_path / "s1.yaml"  # 250 Hz: light enough for a loaded 2-core machine
    text = (
        (REPO / "scenarios" / "test1_S1.yaml")
        .read_text()
        .replace("control_rate: 1000 Hz", "control_rate: 250 Hz")
    )
    scenario.write_text(text)
    bag = tmp_path / "bag"  # no --loop: of a scenario with both loops, up runs cascade and says so
    argv = [str(BIN / "gimbal-ws"), "up", str(scenario), "--record", str(bag), *graph, "--mode", mode]
    # Started before `up` (so without its graph daemon): echo waits for a publisher, then a message.
    echo = subprocess.Popen(
        [str(BIN / "gimbal-ws"), "topic", "echo", "/gimbal/los_rate", "--once", "--timeout", "120"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    up = Up([*argv, "--set", f"duration={duration} s", "--run-dir", str(tmp_path / "run")], env)
    try:
        deadline = time.monotonic() + 240
        while echo.poll() is None and up.popen.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        if echo.poll() is None:  # `up` ended before the plant published (or the bound passed)
            echo.kill()
        out, err = echo.communicate(timeout=30)
        assert echo.returncode == 0, (err, "".join(up.lines[-20:]))
        msg = yaml.safe_load(out.split("---")[0])
        assert msg["header"]["frame_id"] == "gimbal_inner"
        assert msg["header"]["stamp"]["sec"] < duration  # simulation time, within the scenario
        up.wait_line(f"the scenario runs {duration} s of simulation time", 30)
        # The plant exits after its last step and `up` stops the rest: bounded by the run's own pace.
        deadline = time.monotonic() + 300
        while up.popen.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        code = up.popen.poll()
    finally:
        if echo.poll() is None:
            echo.kill()
            echo.wait(timeout=30)
        up.stop()
        up.pump.join(timeout=10)
    text = "".join(up.lines)
    said = [line for line in up.lines if line.startswith("gimbal-ws up:")]
    # A loaded machine may degrade a real-time run: then up exits 1 and its last line says why.
    degraded = said[-1].startswith("gimbal-ws up: exit 1: degraded real-time run: ")
    assert code == (1 if degraded else 0), text
    summary = [s for s in said if s.startswith("gimbal-ws up: real time: ") and "ticks overran" in s]
    assert len(summary) == (1 if mode == "realtime" else 0), text
    assert not (degraded and mode == "lockstep"), text
    assert f"the scenario's {duration} s are done; stopped the graph" in text
    assert "every process stopped cleanly" in text
    # ended by the plant's report of its last step (protocol.Done); in real time it logs it too
    assert mode == "lockstep" or "duration done" in text
    assert "gimbal-ws up: test1_S1: the cascade loop of traditional and cascade" in text
    # The recording carries a run's metadata: the run, and the parameters the nodes were given.
    metadata = read_summary(bag).metadata
    assert metadata["run"]["loop"] == "cascade" and metadata["run"]["time_mode"] == mode
    assert {json.loads(p)["mode"] for p in metadata["parameters"].values()} == {mode}
    if mode == "realtime":  # the plant's timing, where the runner's recording has it
        assert metadata["realtime"]["ticks"] == str(duration * 250)
    else:
        assert "realtime" not in metadata


def test_up_refuses_set_without_a_scenario(tmp_path) -> None:
    out = subprocess.run(
        [str(BIN / "gimbal-ws"), "up", "--set", "duration=5", "--run-dir", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2 and "--set changes a scenario" in out.stderr and "Traceback" not in out.stderr
