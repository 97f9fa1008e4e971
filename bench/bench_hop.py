"""hop: per-hop latency on the loop path (bench/pingpong.py: two processes, JointState, the LOOP
QoS), both executors."""

from __future__ import annotations

import subprocess
import sys
from typing import Any

import numpy as np
from harness import BENCH, domain_env, json_line, load, pct, ratio, stop_process


def run(a) -> dict[str, Any]:
    """Two-process ping-pong (JointState, the LOOP QoS): one hop = half a round trip."""
    out: dict[str, Any] = {
        "n": a.hop_n,
        "message": "sensor_msgs/JointState",
        "qos": "gimbal_common.ros.qos.LOOP",
    }
    for executor in ("events", "single_threaded"):
        claim, env = domain_env()
        py = [sys.executable, str(BENCH / "pingpong.py")]
        la = load()
        echo = subprocess.Popen([*py, "echo", "--executor", executor], env=env, stdout=subprocess.DEVNULL)
        try:
            ping = subprocess.run(
                [*py, "ping", "--executor", executor, "--n", str(a.hop_n), "--warmup", str(a.hop_n // 10)],
                env=env,
                capture_output=True,
                text=True,
                timeout=120,
            )
        finally:
            stop_process(echo)
            claim.release()
        data = json_line(ping.stdout)
        if "error" in data:
            raise RuntimeError(f"ping-pong ({executor}): {data['error']}")
        hop_us = np.asarray(data["rtt_ns"]) / 2e3
        out[executor] = {
            "hop_p50_us": pct(hop_us, 50),
            "hop_p90_us": pct(hop_us, 90),
            "hop_p99_us": pct(hop_us, 99),
            "loadavg": la,
        }
        print(f"  hop {executor}: p50 {out[executor]['hop_p50_us']:.0f} us")
    out["single_threaded_over_events_p50"] = ratio(
        out["single_threaded"]["hop_p50_us"], out["events"]["hop_p50_us"]
    )
    return out


def lines(r: dict[str, Any]) -> list[str]:
    h = r.get("hop")
    if not h:
        return []
    return [
        f"{'hop latency p50 / p99':34s}"
        f" events {h['events']['hop_p50_us']:.0f} / {h['events']['hop_p99_us']:.0f} us,"
        f" single_threaded {h['single_threaded']['hop_p50_us']:.0f}"
        f" / {h['single_threaded']['hop_p99_us']:.0f} us"
    ]
