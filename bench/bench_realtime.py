"""realtime: control-period jitter at 1 kHz in realtime mode, plant_node alone and the full graph,
at normal priority and SCHED_FIFO, seen at a probe (bench/rt_probe.py) and by the plant itself."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from harness import BENCH, NODE_EXES, domain_env, json_line, load, pct, stop_process

from gimbal_common import protocol


def jitter(intervals_ns: list[int], period_us: float) -> dict[str, float]:
    iv = np.asarray(intervals_ns) / 1e3
    dev = np.abs(iv - period_us)
    return {
        "samples": int(iv.size),
        "period_mean_us": float(iv.mean()) if iv.size else float("nan"),
        "jitter_p50_us": pct(dev, 50),
        "jitter_p99_us": pct(dev, 99),
        "jitter_max_us": float(dev.max()) if iv.size else float("nan"),
    }


def run(a) -> dict[str, Any]:
    """Realtime mode at 1 kHz: inter-arrival jitter of /clock and /gimbal/joint_states at a probe,
    and the plant's own period jitter (its protocol.Jitter report), at normal priority and with
    ``realtime_priority:=50`` (SCHED_FIFO; reported as refused where not permitted)."""
    out: dict[str, Any] = {"rate_hz": 1000.0, "seen_at": "probe process (includes DDS delivery)"}
    bindir = Path(sys.executable).parent
    cases = []
    for name, exes in (("plant_alone", ["plant_node"]), ("full_graph", list(NODE_EXES))):
        cases += [(name, exes, []), (name + "_fifo", exes, ["-p", "realtime_priority:=50"])]
    tmp = Path(tempfile.mkdtemp(prefix="bench_rt_"))
    for name, exes, plant_extra in cases:
        claim, env = domain_env()
        la = load()
        plant_log = tmp / f"{name}_plant.log"
        procs = []
        reports = protocol.Channel()  # the plant's protocol.Jitter at exit comes on it
        with open(plant_log, "w") as log:
            for exe in exes:
                plant = exe == "plant_node"
                extra = plant_extra if plant else []
                procs.append(
                    subprocess.Popen(
                        [str(bindir / exe), "--ros-args", "-p", "control_rate:=1000.0", *extra],
                        env={**env, **reports.env} if plant else env,
                        pass_fds=reports.pass_fds if plant else (),
                        stdout=log if plant else subprocess.DEVNULL,
                        stderr=subprocess.STDOUT if plant else subprocess.DEVNULL,
                    )
                )
            reports.started()
            try:
                probe = subprocess.run(
                    [sys.executable, str(BENCH / "rt_probe.py"), "--duration", str(a.rt_duration)],
                    env=env,
                    capture_output=True,
                    text=True,
                    timeout=120,
                )
            finally:
                for proc in procs:
                    stop_process(proc)
                claim.release()
        data = json_line(probe.stdout)
        if "error" in data:
            raise RuntimeError(f"realtime probe ({name}): {data['error']}")
        out[name] = {t: jitter(v, 1000.0) for t, v in data["intervals_ns"].items()} | {"loadavg": la}
        out[name]["plant_own"] = plant_jitter(plant_log.read_text() + "".join(reports.lines()))
        clk, own = out[name]["/clock"], out[name]["plant_own"]
        print(
            f"  realtime {name}: /clock jitter p50 {clk['jitter_p50_us']:.0f} us,"
            f" p99 {clk['jitter_p99_us']:.0f} us; plant's own p50 {own.get('p50_us')} us,"
            f" p99 {own.get('p99_us')} us ({own.get('scheduling')})"
        )
    shutil.rmtree(tmp, ignore_errors=True)
    return out


def plant_jitter(log: str) -> dict[str, Any]:
    """The plant's own period jitter (its ``protocol.Jitter`` report at exit) and its scheduling,
    from its log and its reports."""
    out: dict[str, Any] = {"scheduling": "normal"}
    for line in log.splitlines():
        report = protocol.parse(line)
        if isinstance(report, protocol.Jitter):
            out["p50_us"], out["p99_us"] = report.p50_us, report.p99_us
        elif "SCHED_FIFO priority" in line:
            out["scheduling"] = "SCHED_FIFO 50"
        elif "realtime_priority" in line and "normal priority" in line:
            out["scheduling"] = "refused: " + line.split("realtime_priority", 1)[1].strip()
    return out


def lines(r: dict[str, Any]) -> list[str]:
    rt = r.get("realtime")
    if not rt:
        return []
    out = []
    for name in ("plant_alone", "plant_alone_fifo", "full_graph", "full_graph_fifo"):
        c, own = rt[name]["/clock"], rt[name].get("plant_own", {})
        out.append(
            f"{'realtime 1 kHz ' + name:34s}"
            f" at probe p50 {c['jitter_p50_us']:.0f} / p99 {c['jitter_p99_us']:.0f} us;"
            f" plant's own p50 {own.get('p50_us', math.nan):.0f}"
            f" / p99 {own.get('p99_us', math.nan):.0f} us"
            f" ({own.get('scheduling', '?')})"
        )
    return out
