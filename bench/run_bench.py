"""Benchmarks of the simulator (issue 8): graph against the in-process engine, executors, hop latency,
cost against control rate and recorded topics, memory per node, realtime jitter, profiles.

Every figure is measured in this one run, on this machine, and compared against a baseline measured
in the same run (the engine's real-time factor, SingleThreadedExecutor's figures). The machine is
shared: each measurement carries the load average when it started; repeated ones report the median.

    python bench/run_bench.py --out bench/results.json            # make bench
    python bench/run_bench.py --quick --sections engine,recorder  # seconds (the smoke test)
    python bench/run_bench.py --paper                             # also time `gimbal-ws paper`
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import speed  # noqa: E402 - bench/speed.py
from tables import format_table  # noqa: E402 - bench/tables.py

ROOT = Path(__file__).resolve().parent.parent
BENCH = Path(__file__).resolve().parent
SCENARIO = ROOT / "scenarios" / "test2_a2.yaml"
SECTIONS = ("engine", "graph", "rates", "hop", "recorder", "realtime", "profile", "speed")
RATES = (250.0, 500.0, 1000.0, 2000.0, 4000.0)
PYSPY_RATE = 250
TICKS = os.sysconf("SC_CLK_TCK")
NODE_EXES = ("plant_node", "gyro_node", "controller_node", "base_motion_node")


# ------------------------------------------------------------------ helpers
def load() -> list[float]:
    return [round(v, 2) for v in os.getloadavg()]


def cpu_times() -> list[int] | None:
    """The machine's CPU time counters (/proc/stat 'cpu' line: user nice system idle iowait irq
    softirq steal), or None where there is no /proc/stat."""
    try:
        with open("/proc/stat") as f:
            return [int(v) for v in f.readline().split()[1:9]]
    except (OSError, ValueError):
        return None


def cpu_split(before: list[int] | None, after: list[int] | None) -> dict[str, float]:
    """Busy and steal fractions of the machine's CPU time between two ``cpu_times()``: steal is time
    the hypervisor gave this VM's CPUs to others, which slows every run on a shared host."""
    if before is None or after is None:
        return {}
    d = [b - a for a, b in zip(before, after, strict=True)]
    total = sum(d) or 1
    return {"busy": 1.0 - (d[3] + d[4]) / total, "steal": d[7] / total}


def median(values: list[float]) -> float:
    return float(statistics.median(values)) if values else float("nan")


def ratio(a: float, b: float) -> float:
    return a / b if b else float("nan")


def config(duration: float, rate: float = 1000.0):
    from gimbal_ws.runconfig import from_scenario
    from gimbal_ws.scenario.loader import load_scenario

    cfg = from_scenario(load_scenario(SCENARIO), "cascade")
    cfg.duration = duration
    cfg.control_rate = rate
    return cfg


def machine() -> dict[str, Any]:
    cpu = "unknown"
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip()
            break
    from importlib.metadata import version

    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "rclpy": version("ros-rclpy"),
        "rmw": os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp"),
        "kernel": platform.release(),
        "loadavg_at_start": load(),
        "commit": _commit(),
    }


def _commit() -> str:
    """The measured tree's commit (with "+dirty" if it has local changes), or BENCH_COMMIT."""
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True
        )
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT, capture_output=True, text=True
        )
    except (OSError, subprocess.CalledProcessError):
        return os.environ.get("BENCH_COMMIT", "unknown")
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def pct(values_us: np.ndarray, q: float) -> float:
    return float(np.percentile(values_us, q)) if values_us.size else float("nan")


class MemorySampler:
    """Samples VmHWM (peak RSS) of this process's children whose command line names a node."""

    def __init__(self, period_s: float = 0.2) -> None:
        self.period_s = period_s
        self.peak_kib: dict[str, int] = {}
        self.pids: dict[str, int] = {}
        self.cpu_s: dict[str, float] = {}  # user + system CPU seconds at the latest sample
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    @staticmethod
    def _label(cmdline: list[str]) -> str | None:
        text = " ".join(cmdline)
        for arg in cmdline:
            if arg.startswith("__node:="):
                return arg.split("=", 1)[1]
        if "recorder_node" in text:
            return "recorder"
        if "gimbal_ws.composed" in text:
            return "composed"
        for exe in NODE_EXES:
            if exe in text:
                return exe.removesuffix("_node")
        return None

    def _sample(self) -> None:
        me = str(os.getpid())
        for entry in Path("/proc").iterdir():
            if not entry.name.isdigit():
                continue
            try:
                status = (entry / "status").read_text()
                fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
                if fields.get("PPid", "").strip() != me:
                    continue
                label = self._label((entry / "cmdline").read_bytes().decode().split("\0"))
                hwm = int(fields.get("VmHWM", "0 kB").split()[0])
                stat = (entry / "stat").read_text().rsplit(")", 1)[1].split()
                cpu = (int(stat[11]) + int(stat[12])) / TICKS  # utime, stime (fields 14, 15)
            except (OSError, ValueError, IndexError):
                continue
            if label is not None:
                self.cpu_s[label] = cpu
                self.peak_kib[label] = max(self.peak_kib.get(label, 0), hwm)
                self.pids[label] = int(entry.name)

    def _run(self) -> None:
        while not self._stop.is_set():
            self._sample()
            self._stop.wait(self.period_s)

    def __enter__(self) -> MemorySampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


def timed_graph(cfg, out_dir: Path, on_start: Callable[[], None] | None = None, **kwargs) -> dict[str, Any]:
    """One run_graph: stepping RTF, and startup measured from outside (call until stepping began,
    estimated at the first progress report as its time minus the steps done at the run's pace)."""
    from gimbal_ws.graph import run_graph

    first: list[tuple[float, int]] = []

    def progress(k: int, n: int) -> None:
        if not first:
            first.append((time.perf_counter(), k))
            if on_start is not None:
                on_start()

    la = load()
    t0 = time.perf_counter()
    ticks = cpu_times()
    res = run_graph(cfg, out_dir, progress=progress, **kwargs)
    split = cpu_split(ticks, cpu_times())
    total = time.perf_counter() - t0
    shutil.rmtree(out_dir, ignore_errors=True)
    startup = float("nan")
    if first and first[0][1] < res.n_steps:
        t_cb, k = first[0]
        startup = (t_cb - t0) - k * res.wall_s / res.n_steps
    return {
        "rtf": res.real_time_factor,
        "wall_s": res.wall_s,
        "total_s": total,
        "overhead_s": total - res.wall_s,
        "startup_s": startup,
        "n_steps": res.n_steps,
        "recorded_msgs": sum(res.recorded.values()),
        "recorded_topics": len(res.recorded),
        "sent_msgs": sum(res.sent.values()),
        "loadavg": la,
        "machine_cpu": split,  # over the whole call (start-up included)
    }


def timed_engine(cfg, record: Path | None = None, compiled: bool | None = None) -> dict[str, Any]:
    from gimbal_ws.engine import run_engine

    la = load()
    t0 = time.perf_counter()
    run_engine(cfg, record=record, compiled=compiled)
    wall = time.perf_counter() - t0
    if record is not None:
        shutil.rmtree(record, ignore_errors=True)
    return {"rtf": cfg.duration / wall, "wall_s": wall, "n_steps": cfg.n_steps, "loadavg": la}


def summarize(runs: list[dict[str, Any]]) -> dict[str, Any]:
    out = {"runs": runs}
    for key in ("rtf", "wall_s", "startup_s", "overhead_s"):
        vals = [r[key] for r in runs if key in r and r[key] == r[key]]
        if vals:
            out[key] = median(vals)
    steal = [r["machine_cpu"]["steal"] for r in runs if r.get("machine_cpu")]
    if steal:
        out["steal"] = median(steal)
    return out


def first_engine_run(tmp: Path) -> dict[str, float]:
    """Wall time of a fresh process's first 10 ms engine run (imports included): with an empty
    numba cache (it compiles), then with the cache it wrote (it loads)."""
    code = (
        "import sys, time; t = time.perf_counter(); sys.path.insert(0, 'bench'); import run_bench;"
        " from gimbal_ws.engine import run_engine; run_engine(run_bench.config(0.01), compiled=True);"
        " print(time.perf_counter() - t)"
    )
    env = {**os.environ, "GIMBAL_NUMBA_CACHE": str(tmp / "numba_cache")}
    out = {}
    for key in ("cold_cache_s", "warm_cache_s"):
        r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True,
                           cwd=ROOT)  # fmt: skip
        out[key] = float(r.stdout.strip().splitlines()[-1])
    return out


# ------------------------------------------------------------------ sections
def bench_engine(a) -> dict[str, Any]:
    cfg = config(a.engine_duration)
    tmp = Path(tempfile.mkdtemp(prefix="bench_engine_"))
    # Warm one-time costs (ETDRK4 coefficients, message type support, imports) outside the timing,
    # as the graph's RTF excludes its start-up.
    timed_engine(config(0.01), tmp / "warm")
    timed_engine(config(0.01), compiled=False)
    res = {
        "duration_s": cfg.duration,
        "engine": summarize([timed_engine(cfg) for _ in range(a.repeats)]),
        "engine_interpreted": summarize([timed_engine(cfg, compiled=False) for _ in range(a.repeats)]),
        "engine_recorded": summarize([timed_engine(cfg, tmp / f"r{i}") for i in range(a.repeats)]),
        "first_run": first_engine_run(tmp),
    }
    shutil.rmtree(tmp, ignore_errors=True)
    return res


def bench_graph(a, mem_out: dict[str, Any]) -> dict[str, Any]:
    """Multi-process and composed, each executor: RTF, startup; memory of the multi-process runs."""
    cfg = config(a.graph_duration)
    tmp = Path(tempfile.mkdtemp(prefix="bench_graph_"))
    res: dict[str, Any] = {"duration_s": cfg.duration, "control_rate_hz": cfg.control_rate}
    peaks: dict[str, list[int]] = {}
    for executor in ("events", "single_threaded"):
        for composed in (False, True):
            name = f"{'composed' if composed else 'multiprocess'}_{executor}"
            runs = []
            for i in range(a.repeats):
                with MemorySampler() as mem:
                    at_start: dict[str, float] = {}

                    def snapshot(mem=mem, at_start=at_start) -> None:
                        mem._sample()
                        at_start.update(mem.cpu_s)

                    run = timed_graph(
                        cfg, tmp / f"{name}{i}", on_start=snapshot, composed=composed, executor=executor
                    )
                # CPU while stepping (from the first progress report to the last sample before exit).
                cpu = {k: v - at_start.get(k, 0.0) for k, v in mem.cpu_s.items()}
                run["cpu_s_stepping"] = cpu
                run["cpu_us_per_step"] = 1e6 * sum(cpu.values()) / run["n_steps"]
                runs.append(run)
                for label, kib in mem.peak_kib.items():
                    peaks.setdefault(f"{label} ({executor})", []).append(kib)
            res[name] = summarize(runs)
            res[name]["cpu_us_per_step"] = median([r["cpu_us_per_step"] for r in runs])
            res[name]["cpu_share_by_process"] = _cpu_shares(runs)
            print(f"  graph {name}: RTF {res[name]['rtf']:.3f}", flush=True)
    # CPU pinning (gimbal_ws.graph.cpu_plan) against none, in alternating pairs: this VM's speed
    # drifts with its host's load, so only runs next to each other compare.
    pairs, steal = [], []
    for i in range(a.repeats):
        pinned = timed_graph(cfg, tmp / f"pinned{i}", pin_cpus=True)
        unpinned = timed_graph(cfg, tmp / f"unpinned{i}", pin_cpus=False)
        pairs.append((pinned["rtf"], unpinned["rtf"]))
        steal.append((pinned["machine_cpu"].get("steal"), unpinned["machine_cpu"].get("steal")))
    res["pinning"] = {
        "pairs_rtf_pinned_unpinned": pairs,
        "pairs_steal_pinned_unpinned": steal,
        "pinned_rtf": median([p for p, _ in pairs]),
        "unpinned_rtf": median([u for _, u in pairs]),
        "pinned_over_unpinned": median([ratio(p, u) for p, u in pairs]),
    }
    print(f"  graph pinned/unpinned (median of pairs): {res['pinning']['pinned_over_unpinned']:.2f}")
    shutil.rmtree(tmp, ignore_errors=True)
    mem_out.update({k: {"vmhwm_mib": max(v) / 1024, "runs": len(v)} for k, v in sorted(peaks.items())})
    return res


def _cpu_shares(runs: list[dict[str, Any]]) -> dict[str, float]:
    total: Counter[str] = Counter()
    for r in runs:
        total.update(r["cpu_s_stepping"])
    s = sum(total.values()) or 1.0
    return {k: v / s for k, v in total.most_common()}


def bench_rates(a) -> dict[str, Any]:
    tmp = Path(tempfile.mkdtemp(prefix="bench_rates_"))
    out: dict[str, Any] = {"engine_duration_s": a.engine_duration, "graph_duration_s": a.rate_duration}
    rows = []
    for rate in a.rates:
        e = timed_engine(config(a.engine_duration, rate))
        g = timed_graph(config(a.rate_duration, rate), tmp / f"r{int(rate)}")
        row = {
            "control_rate_hz": rate,
            "engine_rtf": e["rtf"],
            "engine_us_per_step": 1e6 * e["wall_s"] / e["n_steps"],
            "engine_loadavg": e["loadavg"],
            "graph_rtf": g["rtf"],
            "graph_us_per_step": 1e6 * g["wall_s"] / g["n_steps"],
            "graph_loadavg": g["loadavg"],
        }
        rows.append(row)
        print(f"  rate {rate:.0f} Hz: engine RTF {row['engine_rtf']:.1f}, graph RTF {row['graph_rtf']:.3f}")
    shutil.rmtree(tmp, ignore_errors=True)
    out["rows"] = rows
    return out


def _domain_env() -> tuple[Any, dict[str, str]]:
    from gimbal_ws.isolation import claim_domain, isolated_env

    claim = claim_domain()
    return claim, isolated_env(claim.domain_id)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _json_line(text: str) -> dict[str, Any]:
    for line in reversed(text.splitlines()):
        if line.startswith("{"):
            return json.loads(line)
    raise RuntimeError(f"no JSON result in output: {text[-500:]}")


def bench_hop(a) -> dict[str, Any]:
    """Two-process ping-pong (JointState, the LOOP QoS): one hop = half a round trip."""
    out: dict[str, Any] = {
        "n": a.hop_n,
        "message": "sensor_msgs/JointState",
        "qos": "gimbal_common.ros.qos.LOOP",
    }
    for executor in ("events", "single_threaded"):
        claim, env = _domain_env()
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
            _stop(echo)
            claim.release()
        data = _json_line(ping.stdout)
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


def bench_recorder(a) -> dict[str, Any]:
    """The recorder alone: CPU and wall per message for 1, 4, 11 topics (the graph records 11)."""
    rows = []
    for n_topics in a.rec_topics:
        claim, env = _domain_env()
        tmp = Path(tempfile.mkdtemp(prefix="bench_rec_"))
        py = [sys.executable, str(BENCH / "recorder_throughput.py")]
        la = load()
        rec = subprocess.Popen(
            [*py, "rec", "--topics", str(n_topics), "--n", str(a.rec_n), "--out", str(tmp / "bag")],
            env=env,
            stdout=subprocess.PIPE,
            text=True,
        )
        pub = subprocess.Popen(
            [*py, "pub", "--topics", str(n_topics), "--n", str(a.rec_n)],
            env=env,
            stdout=subprocess.PIPE,
            text=True,
        )
        try:
            rec_out, _ = rec.communicate(timeout=120)
        finally:
            _stop(pub)
            claim.release()
        pub_out = pub.stdout.read() if pub.stdout else ""
        shutil.rmtree(tmp, ignore_errors=True)
        data = _json_line(rec_out)
        if data["received"] != data["expected"]:
            raise RuntimeError(f"recorder received {data['received']} of {data['expected']} messages")
        n = data["expected"]
        row = {
            "topics": n_topics,
            "messages": n,
            "cpu_us_per_msg": 1e6 * data["cpu_s"] / n,
            "wall_us_per_msg": 1e6 * data["wall_s"] / n,
            "publisher_us_per_msg": 1e6 * _json_line(pub_out).get("publish_s", float("nan")) / n,
            "loadavg": la,
        }
        rows.append(row)
        print(f"  recorder {n_topics} topics: {row['cpu_us_per_msg']:.1f} us CPU/msg")
    return {"messages_per_topic": a.rec_n, "rows": rows}


def _jitter(intervals_ns: list[int], period_us: float) -> dict[str, float]:
    iv = np.asarray(intervals_ns) / 1e3
    dev = np.abs(iv - period_us)
    return {
        "samples": int(iv.size),
        "period_mean_us": float(iv.mean()) if iv.size else float("nan"),
        "jitter_p50_us": pct(dev, 50),
        "jitter_p99_us": pct(dev, 99),
        "jitter_max_us": float(dev.max()) if iv.size else float("nan"),
    }


def bench_realtime(a) -> dict[str, Any]:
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
        claim, env = _domain_env()
        la = load()
        plant_log = tmp / f"{name}_plant.log"
        procs = []
        with open(plant_log, "w") as log:
            for exe in exes:
                extra = plant_extra if exe == "plant_node" else []
                procs.append(
                    subprocess.Popen(
                        [str(bindir / exe), "--ros-args", "-p", "control_rate:=1000.0", *extra],
                        env=env,
                        stdout=log if exe == "plant_node" else subprocess.DEVNULL,
                        stderr=subprocess.STDOUT if exe == "plant_node" else subprocess.DEVNULL,
                    )
                )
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
                    _stop(proc)
                claim.release()
        data = _json_line(probe.stdout)
        if "error" in data:
            raise RuntimeError(f"realtime probe ({name}): {data['error']}")
        out[name] = {t: _jitter(v, 1000.0) for t, v in data["intervals_ns"].items()} | {"loadavg": la}
        out[name]["plant_own"] = _plant_jitter(plant_log.read_text())
        clk, own = out[name]["/clock"], out[name]["plant_own"]
        print(
            f"  realtime {name}: /clock jitter p50 {clk['jitter_p50_us']:.0f} us,"
            f" p99 {clk['jitter_p99_us']:.0f} us; plant's own p50 {own.get('p50_us')} us,"
            f" p99 {own.get('p99_us')} us ({own.get('scheduling')})"
        )
    shutil.rmtree(tmp, ignore_errors=True)
    return out


def _plant_jitter(log: str) -> dict[str, Any]:
    """The plant's own period jitter (its ``protocol.Jitter`` report at exit) and its scheduling."""
    from gimbal_common import protocol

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


def _pyinstrument_top(cfg, n: int, record: Path | None = None) -> list[dict[str, Any]]:
    from pyinstrument import Profiler

    from gimbal_ws.engine import run_engine

    prof = Profiler(interval=0.0005)
    prof.start()
    run_engine(cfg, record=record, compiled=False)  # the interpreted loop: the code the nodes run
    prof.stop()
    session = prof.last_session
    own: Counter[str] = Counter()
    stack = [session.root_frame()]
    while stack:
        frame = stack.pop()
        if frame is None:
            continue
        owner = frame.parent if frame.function == "[self]" and frame.parent is not None else frame
        own[f"{Path(owner.file_path or '?').name}:{owner.function}"] += frame.total_self_time
        stack.extend(frame.children)
    total = sum(own.values()) or 1.0
    return [{"function": k, "self_share": v / total} for k, v in own.most_common(n)]


def _pyspy_top(raw: Path, n: int) -> dict[str, Any]:
    leaf: Counter[str] = Counter()
    incl: Counter[str] = Counter()
    total = 0
    for line in raw.read_text().splitlines():
        stack, _, count = line.rpartition(" ")
        if not stack or not count.isdigit():
            continue
        c = int(count)
        total += c
        frames = [
            f.split(" (")[0] + " (" + Path(f.split(" (")[-1].split(":")[0]).name + ")"
            for f in stack.split(";")
        ]
        leaf[frames[-1]] += c
        for f in set(frames):
            incl[f] += c
    t = total or 1
    return {
        "samples": total,
        "self": [{"function": k, "share": v / t} for k, v in leaf.most_common(n)],
        "inclusive": [{"function": k, "share": v / t} for k, v in incl.most_common(n)],
    }


def bench_profile(a) -> dict[str, Any]:
    tmp = Path(tempfile.mkdtemp(prefix="bench_prof_"))
    out: dict[str, Any] = {
        "engine_pyinstrument": {"loadavg": load(), "top_self": _pyinstrument_top(config(1.0), 12)},
        "engine_recorded_pyinstrument": {
            "loadavg": load(),
            "top_self": _pyinstrument_top(config(0.3), 12, record=tmp / "engine_bag"),
        },
    }
    pyspy = shutil.which("py-spy") or str(Path(sys.executable).parent / "py-spy")
    if not Path(pyspy).exists():
        out["nodes_pyspy"] = "py-spy not installed"
        shutil.rmtree(tmp, ignore_errors=True)
        return out
    spies: dict[str, tuple[subprocess.Popen, Path]] = {}
    mem = MemorySampler(period_s=0.05)

    def attach() -> None:  # at the first progress report: the stepping has begun
        mem._sample()
        for label in ("plant", "controller", "recorder"):
            pid = mem.pids.get(label)
            if pid is not None:
                raw = tmp / f"{label}.txt"
                argv = [pyspy, "record", "--pid", str(pid), "--format", "raw", "-o", str(raw)]
                argv += ["--rate", str(PYSPY_RATE), "--nonblocking"]
                spies[label] = (
                    subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE),
                    raw,
                )

    out["graph_run"] = timed_graph(config(a.profile_duration), tmp / "g", on_start=attach)
    nodes: dict[str, Any] = {}
    for label, (proc, raw) in spies.items():
        try:
            _, err = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            err = b"timeout"
        if not raw.exists():
            nodes[label] = {"error": err.decode()[-300:]}
            continue
        top = _pyspy_top(raw, 10)
        # Samples are taken only while the process runs on a CPU: their count over the samples a
        # fully busy process would give (rate x stepping time) is its busy fraction.
        top["busy_fraction_of_stepping"] = top["samples"] / (PYSPY_RATE * out["graph_run"]["wall_s"])
        nodes[label] = top
    out["nodes_pyspy"] = nodes | {"note": "shares of on-CPU samples (py-spy without --idle)"}
    shutil.rmtree(tmp, ignore_errors=True)
    return out


def bench_paper(a) -> dict[str, Any]:
    tmp = Path(tempfile.mkdtemp(prefix="bench_paper_"))
    la = load()
    t0 = time.perf_counter()
    proc = subprocess.run(
        [
            str(Path(sys.executable).parent / "gimbal-ws"),
            "paper",
            "--out",
            str(tmp / "paper"),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t0
    report = tmp / "paper" / "report.md"
    failed = []
    if proc.returncode != 0 and report.exists():  # keep why runs failed before the output goes
        failed = [line for line in report.read_text().splitlines() if "fail" in line.lower()][:20]
    shutil.rmtree(tmp, ignore_errors=True)
    return {
        "wall_s": wall,
        "exit_code": proc.returncode,
        "loadavg": la,
        "loadavg_at_end": load(),
        "stderr_tail": proc.stderr[-1500:],
        "report_failure_lines": failed,
    }


# ------------------------------------------------------------------ report
def table(r: dict[str, Any]) -> str:
    lines = [
        f"machine: {r['machine']['cpu']}, {r['machine']['cores']} cores,"
        f" load {r['machine']['loadavg_at_start']}"
    ]
    failed = {k: v["error"] for k, v in r.items() if isinstance(v, dict) and "error" in v}
    lines += [f"{name + ' FAILED':34s} {err[:200]}" for name, err in failed.items()]
    r = {k: v for k, v in r.items() if k not in failed}
    eng = r.get("engine", {}).get("engine", {}).get("rtf")
    if eng:
        rec = r["engine"]["engine_recorded"]["rtf"]
        interp = r["engine"]["engine_interpreted"]["rtf"]
        first = r["engine"]["first_run"]
        lines.append(f"{'engine (compiled loop)':34s} RTF {eng:9.2f}")
        lines.append(
            f"{'engine, interpreted loop':34s} RTF {interp:9.2f}  ({ratio(interp, eng):.3f} x engine)"
        )
        lines.append(f"{'engine, recorded':34s} RTF {rec:9.2f}  ({ratio(rec, eng):.3f} x engine)")
        lines.append(
            f"{'engine first run in a process':34s} {first['cold_cache_s']:.1f} s compiling,"
            f" {first['warm_cache_s']:.1f} s from the cache"
        )
    g = r.get("graph")
    if g:
        for name in (
            "multiprocess_events",
            "composed_events",
            "multiprocess_single_threaded",
            "composed_single_threaded",
        ):
            rtf = g[name]["rtf"]
            vs = f"{ratio(rtf, eng):.4f} x engine" if eng else ""
            lines.append(
                f"{'graph ' + name:34s} RTF {rtf:9.3f}  ({vs})"
                f" startup {g[name].get('startup_s', float('nan')):.1f} s"
                f" steal {100 * g[name].get('steal', float('nan')):.0f} %"
            )
        if "pinning" in g:
            pin = g["pinning"]
            lines.append(
                f"{'graph multiprocess pinned/unpinned':34s} RTF {pin['pinned_rtf']:.3f} / "
                f"{pin['unpinned_rtf']:.3f}  (median pair ratio {pin['pinned_over_unpinned']:.2f})"
            )
    for row in r.get("rates", {}).get("rows", []):
        lines.append(
            f"{'rate ' + str(int(row['control_rate_hz'])) + ' Hz':34s}"
            f" engine {row['engine_us_per_step']:7.1f} us/step, "
            f"graph {row['graph_us_per_step']:8.1f} us/step"
        )
    h = r.get("hop")
    if h:
        lines.append(
            f"{'hop latency p50 / p99':34s}"
            f" events {h['events']['hop_p50_us']:.0f} / {h['events']['hop_p99_us']:.0f} us,"
            f" single_threaded {h['single_threaded']['hop_p50_us']:.0f}"
            f" / {h['single_threaded']['hop_p99_us']:.0f} us"
        )
    for row in r.get("recorder", {}).get("rows", []):
        lines.append(
            f"{'recorder ' + str(row['topics']) + ' topics':34s} {row['cpu_us_per_msg']:.1f} us CPU/msg"
        )
    for label, m in r.get("memory", {}).items():
        lines.append(f"{'peak RSS ' + label:34s} {m['vmhwm_mib']:.0f} MiB")
    rt = r.get("realtime")
    if rt:
        for name in ("plant_alone", "plant_alone_fifo", "full_graph", "full_graph_fifo"):
            c, own = rt[name]["/clock"], rt[name].get("plant_own", {})
            lines.append(
                f"{'realtime 1 kHz ' + name:34s}"
                f" at probe p50 {c['jitter_p50_us']:.0f} / p99 {c['jitter_p99_us']:.0f} us;"
                f" plant's own p50 {own.get('p50_us', math.nan):.0f}"
                f" / p99 {own.get('p99_us', math.nan):.0f} us"
                f" ({own.get('scheduling', '?')})"
            )
    p = r.get("paper")
    if p:
        lines.append(f"{'gimbal-ws paper':34s} {p['wall_s']:.0f} s (exit {p['exit_code']})")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=BENCH / "results.json")
    parser.add_argument(
        "--sections", default=",".join(SECTIONS), help=f"comma-separated subset of {SECTIONS}"
    )
    parser.add_argument("--quick", action="store_true", help="tiny configuration (smoke test)")
    parser.add_argument(
        "--paper", action="store_true", help="also time `gimbal-ws paper` end to end (minutes)"
    )
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--baseline", default=speed.BASELINE, help="speed: the commit to compare against")
    a = parser.parse_args(argv)
    sections = [s for s in a.sections.split(",") if s]
    unknown = set(sections) - set(SECTIONS)
    if unknown:
        parser.error(f"unknown sections {sorted(unknown)}; choose from {SECTIONS}")
    if a.quick:
        a.repeats = 1
    a.engine_duration = 0.2 if a.quick else 10.0
    a.graph_duration = 0.2 if a.quick else 2.0
    a.rate_duration = 0.1 if a.quick else 0.5
    a.rates = (250.0, 1000.0) if a.quick else RATES
    a.hop_n = 200 if a.quick else 2000
    a.rec_topics = (1, 11) if a.quick else (1, 4, 11)
    a.rec_n = 200 if a.quick else 2000
    a.rt_duration = 1.0 if a.quick else 3.0
    a.profile_duration = 1.0 if a.quick else 3.0

    results: dict[str, Any] = {
        "scenario": SCENARIO.name,
        "loop": "cascade",
        "quick": a.quick,
        "repeats": a.repeats,
        "machine": machine(),
    }
    t_start = time.perf_counter()
    runners: dict[str, Callable[[], dict[str, Any]]] = {
        "engine": lambda: bench_engine(a),
        "graph": lambda: bench_graph(a, results.setdefault("memory", {})),
        "rates": lambda: bench_rates(a),
        "hop": lambda: bench_hop(a),
        "recorder": lambda: bench_recorder(a),
        "realtime": lambda: bench_realtime(a),
        "profile": lambda: bench_profile(a),
        "speed": lambda: speed.bench_speed(a.quick, a.baseline, a.paper),
    }
    for name in SECTIONS:
        if name in sections:
            print(f"[{name}]", flush=True)
            try:
                results[name] = runners[name]()
            except Exception as exc:  # one failed section (a broken tree, a busy machine) is reported
                print(f"  {name} failed: {exc}", flush=True)
                results[name] = {"error": f"{type(exc).__name__}: {exc}"[:2000]}
    if a.paper:
        print("[paper]", flush=True)
        results["paper"] = bench_paper(a)
    graph_ok = "error" not in results.get("graph", {"error": 1})
    if "rtf" in results.get("engine", {}).get("engine", {}) and graph_ok:
        eng = results["engine"]["engine"]["rtf"]
        g = results["graph"]
        results["ratios"] = {
            "engine_recorded_over_engine": ratio(results["engine"]["engine_recorded"]["rtf"], eng),
            "engine_interpreted_over_engine": ratio(results["engine"]["engine_interpreted"]["rtf"], eng),
            **{
                f"{k}_over_engine": ratio(g[k]["rtf"], eng)
                for k in g
                if isinstance(g[k], dict) and "rtf" in g[k]
            },
            "pinned_over_unpinned_multiprocess": g["pinning"]["pinned_over_unpinned"],
            "composed_over_multiprocess_events": ratio(
                g["composed_events"]["rtf"], g["multiprocess_events"]["rtf"]
            ),
            "events_over_single_threaded_multiprocess": ratio(
                g["multiprocess_events"]["rtf"], g["multiprocess_single_threaded"]["rtf"]
            ),
            "events_over_single_threaded_composed": ratio(
                g["composed_events"]["rtf"], g["composed_single_threaded"]["rtf"]
            ),
        }
    results["bench_wall_s"] = time.perf_counter() - t_start
    results["loadavg_at_end"] = load()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(results, indent=1) + "\n")
    print(table(results))
    if "speed" in results and "error" not in results["speed"]:
        header = ["issue 16 target", "unit", "baseline", "new", "ratio", "target", "met"]
        print(format_table(header, speed.table(results["speed"])))
    print(f"written {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
