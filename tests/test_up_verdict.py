"""How ``gimbal-ws up SCENARIO`` ends: the verdict of its run from what its processes reported on
their protocol channels (the runner's realtime report), and a run that degrades on purpose
(a control rate no machine holds in Python) exits 1 and says why."""

from __future__ import annotations

import json

import pytest
from test_live_by_hand import BIN, REPO, Up

from gimbal_common import protocol
from gimbal_ws.graph.isolation import isolated_env
from gimbal_ws.graph.node_process import Reported
from gimbal_ws.live.up import COMPOSED, UpGraph, verdict

EXPECTED = {"/gimbal/los_rate": 3000, "/gimbal/motor/voltage": 3000, "/diagnostics": 12}
GOOD_PLANT = protocol.Realtime(3000, 2, 3.01, 10.0, 300.0, 900.0, 400.0, 800.0, 2000.0, "SCHED_FIFO 50")


def reported(*reports: protocol.Message) -> Reported:
    """A process that reported ``reports`` (as its channel carries them: one line each)."""
    out = Reported()
    for report in reports:
        assert out.take(protocol.parse(protocol.format_line(report)))
    return out


def processes(plant: protocol.Realtime | None, recorded: dict[str, int] | None) -> dict[str, Reported]:
    sent = {"/gimbal/los_rate": 3000, "/diagnostics": 5}
    composed = reported(
        *([plant] if plant else []),
        protocol.Sent("plant", sent),
        protocol.Sent("controller", {"/gimbal/motor/voltage": 3000}),
    )
    out = {COMPOSED: composed}
    if recorded is not None:
        out["recorder"] = reported(protocol.Recorded(recorded))
    return out


def graph(mode: str) -> UpGraph:
    return UpGraph({COMPOSED: ["composed"]}, 3.0, mode=mode, expected=dict(EXPECTED))


def test_a_run_that_held_says_so_in_one_line_and_passes(tmp_path) -> None:
    recorded = {"/gimbal/los_rate": 3000, "/gimbal/motor/voltage": 2999, "/tf": 3000}
    said, short = verdict(graph("realtime"), processes(GOOD_PLANT, recorded), tmp_path)
    assert short is None
    assert said == [
        "real time: SCHED_FIFO 50, plant 3.01 s for 3 s, 2 of 3000 ticks overran (0.1 %), lateness p50 10 µs"
        " / p99 300 µs / max 900 µs, sample to command p50 400 µs / p99 800 µs / max 2.0 ms,"
        " 0 messages not sent, 1 lost"
    ]
    saved = json.loads((tmp_path / "realtime.json").read_text())  # the runner's realtime.json
    assert saved["degraded"] is False and saved["topics"]["/gimbal/motor/voltage"]["lost"] == 1


def test_the_plants_report_of_overruns_degrades_the_run(tmp_path) -> None:
    late = protocol.Realtime(3000, 900, 7.7, 10.0, 9000.0, 20000.0, scheduling="normal")
    said, short = verdict(graph("realtime"), processes(late, None), tmp_path)
    assert said[0].startswith("real time: normal, plant 7.70 s for 3 s, 900 of 3000 ticks overran")
    assert "lost" not in said[0]  # no recorder: nothing could be lost, and nothing is claimed
    assert short == (
        "degraded real-time run: plant overran 900 of 3000 ticks (30.0 %); plant took 7.70 s for 3 s"
    )


def test_messages_lost_or_a_plant_without_a_report_degrade_the_run(tmp_path) -> None:
    recorded = {"/gimbal/los_rate": 2366, "/gimbal/motor/voltage": 3000}
    _, short = verdict(graph("realtime"), processes(None, recorded), tmp_path)
    assert short == (
        "degraded real-time run: the plant reported no timing;"
        " /gimbal/los_rate 21.1 % lost (2366 of 3000 recorded)"
    )


def test_lockstep_says_nothing_unless_the_recorder_lost_messages(tmp_path) -> None:
    whole = {"/gimbal/los_rate": 3000, "/gimbal/motor/voltage": 3000, "/diagnostics": 5}
    assert verdict(graph("lockstep"), processes(None, whole), tmp_path) == ([], None)
    assert verdict(graph("lockstep"), processes(None, None), tmp_path) == ([], None)
    short_by_one = dict(whole, **{"/gimbal/motor/voltage": 2999})
    assert verdict(graph("lockstep"), processes(None, short_by_one), tmp_path) == (
        [],
        "the recorder lost 1 messages (/gimbal/motor/voltage: sent 3000, recorded 2999)",
    )
    assert not (tmp_path / "realtime.json").exists()


@pytest.mark.ros
@pytest.mark.slow
def test_up_of_a_rate_no_machine_holds_exits_1_and_says_why(ros_domain: int, tmp_path) -> None:
    """20 kHz: a 50 µs period, shorter than one step of the Python graph, so every tick overruns."""
    argv = [str(BIN / "gimbal-ws"), "up", str(REPO / "scenarios" / "test1_S1.yaml"), "--composed"]
    argv += ["--set", "control_rate=20000 Hz", "--set", "duration=0.2 s", "--run-dir", str(tmp_path)]
    up = Up(argv, isolated_env(ros_domain))
    try:
        code = up.popen.wait(timeout=240)
    finally:
        up.stop()
        up.pump.join(timeout=10)
    lines = [line for line in up.lines if line.startswith("gimbal-ws up:")]
    text = "".join(up.lines)
    assert code == 1, text
    summary = next(line for line in lines if line.startswith("gimbal-ws up: real time: SCHED"))
    assert "of 4000 ticks overran" in summary
    assert lines.index(summary) < lines.index("gimbal-ws up: every process stopped cleanly\n")
    assert lines[-1].startswith("gimbal-ws up: exit 1: degraded real-time run:"), text
    assert "plant overran" in lines[-1]
    assert json.loads((tmp_path / "realtime.json").read_text())["degraded"] is True
