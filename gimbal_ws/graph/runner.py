"""The graph runner: one run of the node graph, each node its own process, no ros2 launch.

1. claims a private ROS domain (``gimbal_ws.graph.isolation``; LOCALHOST discovery unless opened);
2. writes each node's parameters to a ROS 2 parameter file (``gimbal_ws.graph.parameters``),
   starts the recorder, then the nodes (``gimbal_ws.graph.launch``, ``node_process``);
3. the plant waits until every topic has its subscribers (recorder included) and runs lockstep;
4. on the plant's ``protocol.Done`` report (``supervision``) it stops the recorder (SIGINT: it
   drains and finalizes the bag), then every node (SIGINT, each must exit 0: ``stopping``), and
   checks the recorder's per-topic counts against the publishers' own counts (``protocol.Sent``):
   a lost message fails the run.
5. at its start and stop, removes what dead processes left of Fast DDS's shared memory
   (``gimbal_ws.graph.shared_memory``).

A node that exits early, a plant that reports a stall (naming the silent node: ``stall_report``),
or no progress for ``timeout`` seconds ends the run with ``RunFailed``; the recording so far is
finalized and readable. ``composed=True`` runs every node and the recorder in one process on one
executor.
"""

from __future__ import annotations

import dataclasses
import json
import queue
import signal
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gimbal_common.ros import ports
from gimbal_common.ros.private_run import mark_private

from gimbal_ws.common.errors import RunFailed, RunInterrupted
from gimbal_ws.common.interrupt import RunStop
from gimbal_ws.common.process import python_module
from gimbal_ws.common.timing import real_time_factor
from gimbal_ws.graph import launch
from gimbal_ws.graph.handover import RecorderHandover
from gimbal_ws.graph.isolation import claim_domain, isolated_env
from gimbal_ws.graph.node_process import NodeProcess
from gimbal_ws.graph.parameters import RunPlan, plan_run
from gimbal_ws.graph.pinning import allowed_cpus, cpu_plan
from gimbal_ws.graph.realtime_report import build_report, total_sent
from gimbal_ws.graph.shared_memory import clean_dead_segments
from gimbal_ws.graph.spawner import Spawner, fork_available, shared
from gimbal_ws.graph.stall_report import stall_reports
from gimbal_ws.graph.stopping import stop_completed, stop_failed, stop_interrupted
from gimbal_ws.graph.supervision import INTERRUPTED, supervise
from gimbal_ws.rundata.runconfig import RunConfig


@dataclass
class GraphResult:
    bag: Path
    wall_s: float
    n_steps: int
    recorded: dict[str, int]
    sent: dict[str, int]
    exit_codes: dict[str, int]
    domain_id: int
    log_dir: Path
    extra: dict[str, Any] = field(default_factory=dict)

    sim_s: float = 0.0

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall second of the stepping (start-up and shutdown excluded)."""
        return real_time_factor(self.sim_s, self.wall_s)


def run_graph(
    config: RunConfig,
    out_dir: Path,
    *,
    mode: str = "lockstep",
    composed: bool = False,
    localhost_only: bool = True,
    timeout: float = 5.0,
    executor: str = "events",
    progress: Callable[[int, int], None] | None = None,
    kill_after_steps: tuple[str, int] | None = None,
    pin_cpus: bool = True,
    stop: RunStop | None = None,
    spawn: str | None = None,
) -> GraphResult:
    """Run ``config`` through the node graph; the bag goes to ``out_dir / config.run_name``.

    ``mode="realtime"`` runs the nodes on their own timers, as on hardware: the plant on the wall
    clock, the base-motion and gyro nodes on its /clock (use_sim_time), the controller answering each
    plant sample; the plant stops integrating after ``duration``. Such a run depends on machine load,
    is not repeatable, and its recording starts when the plant does; lost messages are reported in
    ``GraphResult.extra['lost']`` rather than failing the run, and ``extra['realtime']`` holds the
    run's ``RealtimeReport`` (expected/sent/recorded per topic, plant overruns and jitter, whether
    the run was degraded; also ``logs/<run>/realtime.json``).

    A scenario's ``node_kill`` fault: the plant reports the fault's step once it has done it
    (``protocol.Kill``; in lockstep it then holds) and the node is SIGKILLed at once (composed:
    the process of every node, as a crashed component takes its container down); the run fails,
    naming the node. ``kill_after_steps`` (node, k): the same at step k for a node or a process
    (``composed``) of the run's choosing (the chaos tests' kill at a random step), whatever the
    machine's speed.

    ``pin_cpus`` (one process per node): the plant and controllers share one CPU, the other nodes
    the rest (``cpu_plan``).

    ``spawn`` (one process per node): ``"fork"`` (the default where ``os.fork`` is, Linux) forks
    every node process from one server that imported what they need once (``gimbal_ws.graph.spawner``);
    ``"exec"`` starts each node's executable afresh, as ``ros2 run`` does. Each node is its own OS
    process either way, with its own rclpy context.

    ``stop`` (SIGINT/SIGTERM, ``gimbal_ws.common.interrupt``): once requested, every node is stopped at
    once, the recording finalized, and ``RunInterrupted`` raised; a run not started yet is not.
    """
    if stop is not None and stop.requested.is_set():
        raise RunInterrupted(f"{config.run_name}: not started (interrupted)")
    if mode not in ("lockstep", "realtime"):
        raise ValueError(f"mode must be lockstep or realtime, got {mode!r}")
    spawn = spawn or ("fork" if fork_available() else "exec")
    if spawn not in ("fork", "exec"):
        raise ValueError(f"spawn must be fork or exec, got {spawn!r}")
    if kill_after_steps is not None:
        config = config.with_kill(*kill_after_steps)
    realtime = mode == "realtime"
    out_dir = Path(out_dir)
    bag = out_dir / config.run_name
    log_dir = out_dir / "logs" / config.run_name
    param_dir = log_dir / "params"
    param_dir.mkdir(parents=True, exist_ok=True)
    # The fork server first (its imports go on while this process prepares the run): the command's
    # own if it holds one for all its runs (``spawner.serving``), else one for this run alone.
    server = shared() if spawn == "fork" else None
    own_server = None
    if spawn == "fork" and server is None and not composed:
        server = own_server = Spawner(log_dir / "spawner.log")
    try:
        # Once per run: the nodes are given these parameters, and the recording says so. A composed
        # recorder is handed the nodes' messages in-process (gimbal_ws.graph.composed): no
        # subscription of its for their publishers to match before step 0.
        plan = plan_run(config, mode, timeout, executor, recorded=not composed, composed=composed)
        for name, p in plan.params.items():
            launch.write_params(param_dir / f"{name}.yaml", name, p)
        meta_file = log_dir / "metadata.json"
        meta_file.write_text(json.dumps(plan.metadata))
        claim = claim_domain()
        clean_dead_segments()  # what dead processes (a killed run's) left in /dev/shm
    except BaseException:
        if own_server is not None:
            own_server.close()
        raise
    env = isolated_env(claim.domain_id, localhost_only=localhost_only)
    if localhost_only:  # nothing outside the run reaches its nodes: no parameter services, no events
        mark_private(env)
    lines: queue.Queue = queue.Queue()
    procs: dict[str, NodeProcess] = {}
    hurry = stop.hurry if stop is not None else None
    try:
        handover = RecorderHandover(log_dir)  # written once the plant is done (below)
        # An earlier run's in this log directory (its bag removed): read at an interrupted run's
        # stop, its counts would hold the recorder's drain past the grace.
        handover.clear()
        if composed:
            commands = {
                "composed": python_module(
                    "gimbal_ws.graph.composed",
                    *("--params-dir", str(param_dir), "--out", str(bag), "--metadata-json", str(meta_file)),
                    *("--executor", executor, *handover.argv()),
                )
            }
        else:
            rec_argv = python_module("gimbal_ws.recording.recorder_node", "--out", str(bag))
            rec_argv += ["--metadata-json", str(meta_file), *handover.argv()]
            for topic in ports.recorded_topics(plan.node_params, config.port_shape()):  # subscribed at start
                rec_argv += ["--graph-topic", topic]
            commands = {"recorder": rec_argv}
            for name in plan.params:
                commands[name] = launch.command(name, [param_dir / f"{name}.yaml"])
        cpus = cpu_plan(commands, claim.domain_id, allowed_cpus()) if pin_cpus and not composed else {}
        for name, argv in commands.items():  # forked by the server (its imports done) if there is one
            log = log_dir / f"{name}.log"
            procs[name] = NodeProcess.launch(name, argv, env, log, lines, cpus.get(name), server)
        plant = "composed" if composed else "plant"
        done, failure = supervise(procs, plant, lines, config.n_steps, timeout, progress, stop)
        recorder = "recorder" if "recorder" in procs else plant
        if failure == INTERRUPTED:
            stop_interrupted(procs, recorder, hurry)
            raise RunInterrupted(
                f"{config.run_name}: interrupted by {signal.Signals(stop.signum).name} "
                f"(logs: {log_dir}; recording so far: {bag})"
            )
        if failure is None:  # the plant's timing in real time is reported before Done
            handover.write(realtime, plan.expected, config.duration, procs[plant].realtime)
        if failure is not None:
            stop_failed(procs, plant, recorder, hurry)
            said = stall_reports(procs)
            raise RunFailed(f"{config.run_name}: {failure}{said} (logs: {log_dir}; recording so far: {bag})")
        stopped = stop_completed(procs, recorder, hurry)
        return _result(
            config, plan, procs, plant, recorder, stopped.codes, done, bag, claim.domain_id, log_dir, realtime
        )
    finally:
        for proc in procs.values():
            if proc.running:
                proc.kill()
            proc.close()
        if own_server is not None:
            own_server.close()
        clean_dead_segments()  # this run's, if a node of it was killed
        claim.release()


def _result(
    config: RunConfig,
    plan: RunPlan,
    procs: dict[str, NodeProcess],
    plant: str,
    recorder: str,
    exit_codes: dict[str, int],
    wall_s: float | None,
    bag: Path,
    domain_id: int,
    log_dir: Path,
    realtime: bool,
) -> GraphResult:
    """A completed run's result, once every process has stopped: every one must have exited 0 and,
    in lockstep, the recorder must hold every message the publishers say they sent."""
    recorded = procs[recorder].recorded
    sent = total_sent(proc.sent for proc in procs.values())
    bad = {n: c for n, c in exit_codes.items() if c != 0}
    if bad:
        raise RunFailed(f"{config.run_name}: nodes did not exit cleanly: {bad} (logs: {log_dir})")
    lost = {t: (n, recorded.get(t, 0)) for t, n in sent.items() if recorded.get(t, 0) != n}
    if lost and not realtime:  # realtime runs report their losses instead
        detail = ", ".join(f"{t}: sent {s}, recorded {r}" for t, (s, r) in sorted(lost.items()))
        raise RunFailed(f"{config.run_name}: recorder counts differ from the publishers': {detail}")
    result = GraphResult(
        bag,
        float(wall_s),
        config.n_steps,
        recorded,
        sent,
        exit_codes,
        domain_id,
        log_dir,
        sim_s=config.duration,
    )
    result.extra["lost"] = {t: s - r for t, (s, r) in lost.items()}
    if realtime:
        plant_proc = procs.get("plant") or procs[plant]
        plant_report = dataclasses.asdict(plant_proc.realtime) if plant_proc.realtime else {}
        report = build_report(config.duration, plan.expected, sent, recorded, plant_report)
        (log_dir / "realtime.json").write_text(json.dumps(report.as_dict(), indent=1))
        result.extra["realtime"] = report
    return result
