"""Where a by-hand verb's wall time goes (issue 13), against a running graph in this environment's
ROS domain: the interpreter's start (with and without the ros_wheels_bootstrapper's re-exec), the
CLI's own modules, then on the direct path (``--no-daemon``) rclpy's import, its participant,
discovery until the graph is complete, the settle rule, a parameter request; on the daemon path the
daemon's answers. Run by ``bench/bench_verbs.py`` against this tree's ``up`` (``phases``); alone:

    ROS_DOMAIN_ID=N python bench/verb_phases.py    # with a gimbal-ws up running in domain N

Prints one JSON object: phase -> seconds (wall, in the order they happen).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from typing import Any

GUARD = "_ROS_WHEELS_BOOTSTRAP_COMPLETE"  # set once ros_wheels_bootstrapper has re-executed


def _interpreter(env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "pass"], env=env, check=True)
    return time.perf_counter() - t0


def measure() -> dict[str, float]:
    out: dict[str, float] = {}
    shell = {k: v for k, v in os.environ.items() if k != GUARD}
    out["interpreter start, as from a shell (site + bootstrapper re-exec + site)"] = _interpreter(shell)
    out["interpreter start, re-exec already done"] = _interpreter(dict(os.environ, **{GUARD: "1"}))

    mark = time.perf_counter()

    def phase(name: str) -> None:
        nonlocal mark
        now = time.perf_counter()
        out[name] = now - mark
        mark = now

    import gimbal_ws.cli  # noqa: F401
    import gimbal_ws.commands.param  # noqa: F401
    import gimbal_ws.commands.topic  # noqa: F401
    from gimbal_ws.live import daemon_link, probe

    phase("CLI modules (cli, topic, param, probe, daemon_link)")
    try:
        daemon_link.connect().close()
        served = True
    except daemon_link.NoDaemon:
        served = False
    phase("daemon: connect")
    if served:
        graph = daemon_link.graph()
        assert graph is not None
        phase(f"daemon: graph answer ({len(graph.nodes)} nodes, settled {graph.settled})")
        with daemon_link.connect() as link:
            daemon_link.DaemonParams(link, "/controller", 10.0).get(["elevation.outer.kp"])
        phase("daemon: param get answer")
        with daemon_link.connect() as link:
            link.request("subscribe", 10.0, topic="/gimbal/los_rate", timeout=10.0, form="echo")
            next(f for f in link.frames(wait_s=1.0) if f is not None)
        phase("daemon: echo, its first message as text")

    probe.rosimport.install()
    probe.rosimport.lazy_numpy()
    import rclpy  # noqa: F401
    from rclpy.parameter_client import AsyncParameterClient  # noqa: F401

    phase("direct: import rclpy")
    with probe.probe_node("_bench_phases") as node:
        phase("direct: rclpy init + participant")
        deadline = time.monotonic() + 30
        while not probe.graph_snapshot(node)[2] and time.monotonic() < deadline:
            time.sleep(0.02)
        phase("direct: discovery until the graph is complete")
        probe.settled_graph(node)
        phase("direct: the settle rule (from a complete graph)")
    return out


def phases(env: dict[str, str], cwd: Any) -> dict[str, float]:
    """``measure()`` in a process of ``env`` (a graph's domain)."""
    proc = subprocess.run(
        [sys.executable, __file__], env=env, cwd=cwd, capture_output=True, text=True, timeout=300
    )
    if proc.returncode != 0:
        return {"failed": float("nan"), "stderr": proc.stderr[-300:]}  # type: ignore[dict-item]
    return json.loads(proc.stdout.strip().splitlines()[-1])


if __name__ == "__main__":
    print(json.dumps(measure()))
    sys.stdout.flush()
    os._exit(0)
