"""The runner↔node protocol (gimbal_common.protocol): every report survives its text form."""

from __future__ import annotations

import io
import os
import subprocess
import sys

import pytest

from gimbal_common import protocol as p

REPORTS = [
    p.Progress(12, 3000),
    p.Done(3000, 1.25),
    p.Failed("step 3 (t = 0.003 s) stalled for 5 s waiting for /gimbal/motor/voltage"),
    p.Interrupted(7, 100),
    p.Jitter(36.5, 810.0),
    p.Sent("gyro", {"/gimbal/gyro": 3000, "/diagnostics": 3}),
    p.Recorded({"/clock": 3000}),
]


@pytest.mark.parametrize("msg", REPORTS, ids=lambda m: type(m).__name__)
def test_format_then_parse_is_the_identity(msg):
    line = p.format_line(msg)
    assert line.startswith(p.KIND[type(msg)] + " ")
    assert p.parse(line + "\n") == msg


@pytest.mark.parametrize(
    "line",
    ["", "[INFO] [plant]: running", "GIMBAL_PROGRESS x y", "GIMBAL_DONE 3", "GIMBAL_SENT {", "GIMBAL_NOPE 1"],
)
def test_other_lines_are_not_reports(line):
    assert p.parse(line) is None


def test_emit_writes_one_flushed_line_to_the_channel(monkeypatch):
    out = io.StringIO()
    monkeypatch.setattr(p, "channel", lambda: out)
    p.emit(p.Progress(1, 2))
    assert out.getvalue() == "GIMBAL_PROGRESS 1 2\n"


_CHILD = (
    "from gimbal_common import protocol as p; p.emit(p.Progress(1, 2)); p.emit(p.Done(2, 0.5)); print('log')"
)


def test_reports_travel_on_their_own_channel_not_stdout():
    reports = p.Channel()
    child = subprocess.run(
        [sys.executable, "-c", _CHILD],
        env={**os.environ, **reports.env},
        pass_fds=reports.pass_fds,
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    assert list(reports.reports()) == [p.Progress(1, 2), p.Done(2, 0.5)]
    assert child.stdout == "log\n"


def test_a_process_started_by_hand_prints_no_reports():
    env = {k: v for k, v in os.environ.items() if k != p.FD_ENV}
    child = subprocess.run(
        [sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True, timeout=60, check=True
    )
    assert child.stdout == "log\n" and "GIMBAL_" not in child.stderr


def test_a_stale_descriptor_in_the_environment_is_not_written_to():
    """The variable without the pipe (a process that copied the environment): nothing is written,
    not even to whatever that descriptor number is in the child (here its stderr)."""
    child = subprocess.run(
        [sys.executable, "-c", _CHILD],
        env={**os.environ, p.FD_ENV: "2"},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert child.returncode == 0 and child.stdout == "log\n" and "GIMBAL_" not in child.stderr
