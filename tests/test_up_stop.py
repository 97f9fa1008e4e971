"""``gimbal-ws up``'s stop (gimbal_ws.live.up.stop_in_stages): a stage's processes are stopped
together, one that ignores Ctrl-C is killed once the stage's grace is over, and each one's time
to exit is measured."""

from __future__ import annotations

import io
import subprocess
import sys
import threading
import time

from gimbal_ws.live import up

READY = "import sys, signal, time; {}; print('ready', flush=True); time.sleep(120)"


class Lines(io.StringIO):
    def __init__(self) -> None:
        super().__init__()
        self.lines: list[str] = []

    def write(self, text: str) -> int:
        self.lines.append(text)
        return len(text)


def _launch(name: str, setup: str, out: Lines, lock: threading.Lock) -> up.Launched:
    popen = subprocess.Popen(
        [sys.executable, "-c", READY.format(setup)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    launched = up.Launched(name, popen)
    launched.start_pump(out, lock)
    return launched


def test_a_stage_stops_together_and_a_process_that_ignores_ctrl_c_is_killed() -> None:
    out, lock = Lines(), threading.Lock()
    procs = {
        "stubborn": _launch("stubborn", "signal.signal(signal.SIGINT, signal.SIG_IGN)", out, lock),
        "polite": _launch("polite", "signal.signal(signal.SIGINT, lambda *_: sys.exit(0))", out, lock),
        "later": _launch("later", "signal.signal(signal.SIGINT, lambda *_: sys.exit(0))", out, lock),
    }
    try:
        deadline = time.monotonic() + 60  # start-up on a loaded machine: a bounded wait for all three
        while sum("ready" in line for line in out.lines) < 3:
            assert time.monotonic() < deadline, out.lines
            time.sleep(0.05)
        codes, took = up.stop_in_stages(procs, [(["stubborn", "polite", "missing"], 2.0), (["later"], 2.0)])
    finally:
        for p in procs.values():
            if p.popen.poll() is None:
                p.popen.kill()
                p.popen.wait()
    assert codes == {"stubborn": -9, "polite": 0, "later": 0}
    assert set(took) == {"stubborn", "polite", "later"}
    assert took["stubborn"] >= 2.0  # it had the whole grace, then SIGKILL
    # The polite one was signalled with the stubborn one, not after its grace: it exited first.
    assert took["polite"] < took["stubborn"]
