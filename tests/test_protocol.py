"""The runner↔node protocol (gimbal_common.protocol): every report survives its text form."""

from __future__ import annotations

import io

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
