"""Lockstep nodes started by hand: the waiting plant says every 2 s what it waits for, and every
node exits 0 once ``duration`` is done."""

from __future__ import annotations

import os
import selectors
import time

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _read_until(proc, needle: str, timeout_s: float) -> str:
    """The process's output so far, read until ``needle`` appears (or ``timeout_s``)."""
    out = ""
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    os.set_blocking(proc.stdout.fileno(), False)
    deadline = time.monotonic() + timeout_s
    while needle not in out and time.monotonic() < deadline:
        if sel.select(timeout=0.2):
            out += proc.stdout.read() or ""
    return out


def test_waiting_plant_says_what_it_waits_for_then_every_node_exits_0_after_duration(ros_procs):
    common = ["-p", "mode:=lockstep", "-p", "duration:=0.2"]
    plant = ros_procs.start(["plant_node", "--ros-args", *common])
    text = _read_until(plant, "waiting to start", 20)
    assert "waiting to start" in text, text
    line = next(ln for ln in text.splitlines() if "waiting to start" in ln)
    # Nobody announced: the plant names its inputs' missing publishers.
    assert "/base/twist has no publisher (base_motion_node missing)" in line, line
    assert "/gimbal/motor/voltage has no publisher (controller_node missing)" in line, line
    others = [
        ros_procs.start([exe, "--ros-args", *common])
        for exe in ("gyro_node", "controller_node", "base_motion_node")
    ]
    for proc in [plant, *others]:
        assert proc.wait(timeout=60) == 0, (proc.args, _read_until(proc, "\0", 0.1))
