"""``gimbal-ws up``: the whole graph for interactive use, in the user's own ROS domain (the
launch-file equivalent; no private domain, so the user's tools see it).

Each node runs as its own process with its parameter files: the packages' ``config/*.yaml`` (the
nodes' defaults) without a scenario, the runner's resolved parameters with one; composed, every
node in one process (``gimbal_ws.graph.composed``, its nodes handing each other their messages
in-process and publishing on DDS to whoever listens from outside: the verbs, the recorder, the
bridge), the real-time default where the cores are fewer than one process per node needs
(``gimbal_ws.graph.realtime_plan``). Optional: the
recorder (``--record DIR``) and the Foxglove bridge (``--foxglove [[HOST:]PORT]``). Always: the graph daemon
(``gimbal_ws.live.graph_daemon``) for the graph's lifetime, which answers the by-hand verbs in this
domain without a discovery of their own; if it fails, the verbs discover directly and the graph runs
on. Each process's output
is printed with its name in front, as ``ros2 launch`` does; the nodes and the recorder report to
``up`` as to the runner (``gimbal_common.protocol``), so that a scenario's run ends with its
verdict (``verdict``: in real time the runner's realtime report, degraded exits 1; in lockstep a
word only when the recorder lost messages). Ctrl-C (or SIGTERM) stops the recorder
and the bridge first (the recorder drains and finalizes the bag), then the nodes, each stage's
processes together (``gimbal_ws.common.process``); a stage gets its grace (RECORDER_STOP_GRACE_S,
then process.STOP_GRACE_S) before what is left of it is killed; a second Ctrl-C cuts the waits
short.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path

from gimbal_common import protocol
from gimbal_ws.common import process
from gimbal_ws.common.errors import UserError
from gimbal_ws.common.interrupt import RunStop
from gimbal_ws.graph.handover import RecorderHandover
from gimbal_ws.graph.isolation import CLAIMED_ENV, DomainClaim, hold_domain
from gimbal_ws.graph.node_process import Reported
from gimbal_ws.graph.realtime_report import RealtimeReport, build_report, total_sent

# The recorder's stage waits longer than a node's (process.STOP_GRACE_S): a recorder killed while
# it finalizes loses the recording (the MCAP has no summary). Measured at a load of 13: recorder
# 1.4 s, bridge 1.2 s, plant 1.5 s.
RECORDER_STOP_GRACE_S = 30.0
SLOW_STOP_S = 3.0  # a process that took longer to exit is named in the final report
RECORDER_DRAIN_S = 1.0  # s the recorder drains at stop without a scenario (the graph runs on)
DAEMON = "graph_daemon"  # up's process that answers the verbs (gimbal_ws.live.graph_daemon)
SAID = ("stopping the graph (again to hurry)", "cutting the waits short")
DEFAULT_LOOP = "cascade"  # of a scenario with both loops (the nodes' own default too)
COMPOSED = "composed"  # up's one process of the composed graph


class Reports(Reported):
    """What one of up's processes reports (``Reported``), and whether the plant has reported the
    scenario's last step (``done``: ``protocol.Done``, after its ``protocol.Realtime``)."""

    def __init__(self) -> None:
        super().__init__()
        self.done = threading.Event()

    def take(self, report: protocol.Message | None) -> bool:
        if isinstance(report, protocol.Done):
            self.done.set()
            return True
        return super().take(report)


def print_lines(name: str, stream, out, lock: threading.Lock) -> None:
    """Each line of a process's output to ``out``, its name in front (as ``ros2 launch``)."""
    for line in stream:  # the runner's reports never come here (gimbal_common.protocol)
        with lock:
            out.write(f"[{name}] {line}")
            out.flush()


def launch(
    name: str,
    argv: list[str],
    env: dict[str, str],
    out,
    lock: threading.Lock,
    reported: Reported | None = None,
) -> process.Process:
    """Start one of up's processes, tied to ``up``, its output printed with its name; with
    ``reported``, on a report channel of its own (``protocol.Channel``, as the runner's), what it
    reports kept there."""
    channel = protocol.Channel() if reported is not None else None
    extra = channel.env if channel is not None else {}
    try:
        popen = process.start(
            argv,
            {**env, **extra},
            stdout=process.subprocess.PIPE,
            text=True,
            pass_fds=channel.pass_fds if channel is not None else (),
        )
    finally:
        if channel is not None:
            channel.started()
    proc = process.Process(name, popen)
    proc.read_with(print_lines, name, popen.stdout, out, lock)
    if channel is not None:
        proc.read_with(reported.read, channel)
    return proc


@dataclass
class UpGraph:
    """What ``up`` starts: each node's command line; the run's duration in simulated seconds (0:
    until stopped); what ``up`` says about the scenario; the metadata of its recording (with a
    scenario: a run's, ``gimbal_ws.graph.parameters.RunPlan.metadata``, in ``metadata_file``);
    the time mode, and per topic what a complete run sends (``RunPlan.expected``)."""

    commands: dict[str, list[str]]
    duration: float = 0.0
    said: list[str] = field(default_factory=list)
    metadata_file: Path | None = None
    mode: str = "realtime"
    expected: dict[str, int] = field(default_factory=dict)

    @property
    def plant_process(self) -> str:
        """The process whose exit 0 ends a scenario's run: the plant's, or the composed one."""
        return COMPOSED if COMPOSED in self.commands else "plant"


def scenario_loop(loops: list[str], loop: str | None) -> tuple[str, str]:
    """The loop ``up`` runs of a scenario with ``loops`` (``--loop``, else its own; of ``loop:
    both``, DEFAULT_LOOP) and the line that says so."""
    if loop is not None:
        return loop, f"the {loop} loop"
    if len(loops) == 1:
        return loops[0], f"the {loops[0]} loop (the scenario's)"
    others = ", ".join(lp for lp in loops if lp != DEFAULT_LOOP)
    return DEFAULT_LOOP, f"the {DEFAULT_LOOP} loop of {' and '.join(loops)} (--loop {others} runs the other)"


def plan_graph(
    scenario: Path | None,
    loop: str | None,
    mode: str,
    run_dir: Path,
    recorded: bool,
    settings: list | None = None,
    composed: bool | None = False,
) -> UpGraph:
    """argv of every node: its parameter files, then the mode (without a scenario, the plant's
    lockstep start waits for whoever announced: ``gimbal_common.ros.lockstep``). With a scenario,
    the runner's parameters (``plan_run``) for one loop (``scenario_loop``): the plant reports the
    scenario's last step (``protocol.Done``), which ends ``up``, and waits, as under the runner, to
    be stopped after the recorder (which drains while the publishers still hold what it has not
    taken: a plant that exited took with it what a lagging recorder had yet to read). The
    parameter files and the recording's metadata go to ``run_dir``. ``composed``: one process for every node
    (None: in real time where the cores hold too few for one process per node, and ``up`` says
    which it chose)."""
    from gimbal_common.ros import ports

    from gimbal_ws.graph import launch

    chose: list[str] = []
    if composed is None:
        from gimbal_ws.graph.pinning import cpu_count
        from gimbal_ws.graph.realtime_plan import choose_graph

        composed, said = choose_graph(None, cpu_count()) if mode == "realtime" else (False, "")
        if said:
            chose.append(f"real time: {said}")
    if scenario is None:
        if composed:
            nodes = [f"{n}=" + ",".join(map(str, launch.default_param_files(n))) for n in ports.NODES]
            argv = [a for n in nodes for a in ("--node", n)] + ["--set", f"mode:={mode}"]
            from gimbal_ws.graph.parameters import graph_priority

            if priority := graph_priority(mode, composed):  # SCHED_FIFO as the runner's graph
                argv += ["--set", f"realtime_priority:={priority}"]
            return UpGraph({COMPOSED: composed_command(argv)}, said=chose)
        return UpGraph(
            {
                name: launch.command(name, launch.default_param_files(name), [f"mode:={mode}"])
                for name in ports.NODES
            },
            said=chose,
        )

    from gimbal_ws.graph.parameters import plan_run
    from gimbal_ws.rundata.runconfig import from_scenario
    from gimbal_ws.scenario.loader import load_scenario

    loaded = load_scenario(scenario, settings=settings)
    chosen, said = scenario_loop(loaded.loops, loop)
    config = from_scenario(loaded, chosen)
    plan = plan_run(config, mode, timeout=5.0, executor="events", recorded=recorded, composed=composed)
    params = plan.params
    # The start gate's bound, as the runner's start-up: nodes started together on a loaded 2-core
    # machine took over 30 s to come up.
    params["plant"]["startup_timeout"] = max(float(params["plant"].get("startup_timeout", 0.0)), 60.0)
    param_dir = run_dir / "params"
    param_dir.mkdir(parents=True, exist_ok=True)
    commands: dict[str, list[str]] = {}
    for name, p in params.items():
        path = param_dir / f"{name}.yaml"
        launch.write_params(path, name, p)
        commands[name] = launch.command(name, [path])
    if composed:
        commands = {COMPOSED: composed_command(["--params-dir", str(param_dir)])}
    metadata_file = run_dir / "metadata.json"
    metadata_file.write_text(json.dumps(plan.metadata))
    said_all = [*chose, f"{config.scenario}: {said}"]
    return UpGraph(commands, config.duration, said_all, metadata_file, mode, dict(plan.expected))


def composed_command(args: list[str]) -> list[str]:
    """The composed graph's process without a recorder of its own (``gimbal_ws.graph.composed``)."""
    return process.python_module("gimbal_ws.graph.composed", *args)


def bring_up(
    scenario: Path | None,
    *,
    loop: str | None = None,
    mode: str = "realtime",
    record: Path | None = None,
    foxglove_port: int | None = None,
    foxglove_host: str = "127.0.0.1",
    run_dir: Path,
    settings: list | None = None,
    composed: bool | None = False,
    out=sys.stdout,
) -> int:
    """Start everything, wait for Ctrl-C/SIGTERM, for the end of a scenario's duration (the plant
    exits 0) or for a node to exit, stop everything; the exit code is 0 when every process exited
    cleanly and a scenario's run held (``verdict``)."""
    graph = plan_graph(
        scenario, loop, mode, run_dir, recorded=record is not None, settings=settings, composed=composed
    )
    commands, duration = graph.commands, graph.duration
    claim = reserve_domain()
    from gimbal_ws.graph.shared_memory import clean_dead_segments

    clean_dead_segments()  # what dead processes left of Fast DDS's shared memory (at the end too)
    # The daemon first: it listens while the nodes start, so it has the graph when they are up.
    extra: dict[str, list[str]] = {DAEMON: process.python_module("gimbal_ws.live.graph_daemon", "--replace")}
    handover = RecorderHandover(run_dir)  # written once the scenario is done (below)
    if record is not None:
        extra["recorder"] = process.python_module("gimbal_ws.recording.recorder_node", "--out", str(record))
        if not duration:  # the graph keeps publishing while the recorder stops: no quiet, a short drain
            extra["recorder"] += ["--drain-max", str(RECORDER_DRAIN_S)]
        # (a scenario's graph is idle once the plant is done: the runner's drain, the recorder's default)
        if graph.metadata_file is not None:  # a run's metadata: the run, the scenario, the parameters
            extra["recorder"] += ["--metadata-json", str(graph.metadata_file)]
        if duration:  # what is known once the plant is done, read at the recorder's stop
            handover.clear()  # a previous up's in this run directory
            extra["recorder"] += handover.argv()
    if foxglove_port is not None:
        extra["foxglove"] = process.python_module(
            "gimbal_ws.live.foxglove_bridge", "--port", str(foxglove_port), "--host", foxglove_host
        )

    lock = threading.Lock()
    procs: dict[str, process.Process] = {}
    # What the nodes and the recorder report (the bridge and the daemon report nothing).
    reported = {name: Reports() for name in {**extra, **commands} if name in commands or name == "recorder"}
    from gimbal_ws.live import discovery

    env = discovery.environment(dict(os.environ, PYTHONUNBUFFERED="1"), run_dir)
    with RunStop(said=SAID).installed() as stop:
        try:
            for name, argv in {**extra, **commands}.items():  # recorder and bridge first: they miss nothing
                procs[name] = launch(name, argv, env, out, lock, reported.get(name))
            with lock:
                domain = discovery.domain_label()
                names = ", ".join(procs)
                out.write(f"gimbal-ws up: {names} running in ROS domain {domain} ({mode}); Ctrl-C stops\n")
                for line in graph.said:
                    out.write(f"gimbal-ws up: {line}\n")
                if duration:
                    out.write(
                        f"gimbal-ws up: the scenario runs {duration:g} s of simulation time, then everything"
                        " stops (--set duration=... changes it)\n"
                    )
                out.flush()
            failed = finished = None
            daemon_noted = False
            while not stop.requested.wait(0.2):
                if duration and reported[graph.plant_process].done.is_set():
                    finished = f"the scenario's {duration:g} s are done"
                    break
                for name, proc in procs.items():
                    code = proc.poll()
                    if code is None:
                        continue
                    if name == DAEMON:  # the verbs fall back to their own discovery: the graph runs on
                        if not daemon_noted:
                            daemon_noted = True
                            with lock:
                                out.write(
                                    f"gimbal-ws up: the graph daemon exited with code {code};"
                                    " the verbs discover the graph themselves (slower)\n"
                                )
                        continue
                    failed = f"{name} exited with code {code}"
                    break
                if failed:
                    break
            if finished:  # before the recorder stops: its drain target, the plant's timing
                plant_report = reported[graph.plant_process].realtime
                handover.write(graph.mode != "lockstep", graph.expected, graph.duration, plant_report)
        finally:
            # The recorder and the bridge first (the recorder drains while the graph still runs), then
            # the nodes; a second Ctrl-C cuts the waits short.
            stages = [
                (["recorder", "foxglove", DAEMON], RECORDER_STOP_GRACE_S),
                ([n for n in procs if n in commands], process.STOP_GRACE_S),
            ]
            stopped = process.stop_in_stages(procs, stages, stop.hurry)
            codes, took = stopped.codes, stopped.took
            clean_dead_segments()
            if claim is not None:
                claim.release()
    bad = {n: c for n, c in codes.items() if c != 0}
    slow = {n: t for n, t in took.items() if t > SLOW_STOP_S}
    said, short = verdict(graph, reported, run_dir) if finished else ([], None)
    with lock:
        if slow:
            out.write(
                "gimbal-ws up: slow to stop: " + ", ".join(f"{n} {t:.1f} s" for n, t in slow.items()) + "\n"
            )
        if finished:
            out.write(f"gimbal-ws up: {finished}; stopped the graph\n")
        for line in said:
            out.write(f"gimbal-ws up: {line}\n")
        if failed:
            out.write(f"gimbal-ws up: stopped because {failed}\n")
        if bad:
            out.write(f"gimbal-ws up: processes that did not exit cleanly: {bad}\n")
        else:
            out.write("gimbal-ws up: every process stopped cleanly\n")
        if record is not None:
            out.write(f"gimbal-ws up: recording in {record}\n")
        if short:
            out.write(f"gimbal-ws up: exit 1: {short}\n")
        out.flush()
    return 1 if (bad or failed or short) else 0


def run_report(graph: UpGraph, reported: dict[str, Reported]) -> RealtimeReport:
    """The runner's report of a completed run (``realtime_report.build_report``) from what up's
    processes reported: the nodes' sent counts, the recorder's (none without ``--record``, or
    if it never drained), the plant's timing."""
    recorder = reported.get("recorder")
    recorded = recorder.recorded if recorder is not None and recorder.drained.is_set() else None
    sent = total_sent(r.sent for r in reported.values())
    plant = reported[graph.plant_process].realtime
    timing = dataclasses.asdict(plant) if plant is not None else {}
    return build_report(graph.duration, graph.expected, sent, recorded, timing)


def verdict(graph: UpGraph, reported: dict[str, Reported], run_dir: Path) -> tuple[list[str], str | None]:
    """How a completed scenario's run held: the lines to say, and why it fell short (exit 1) or
    None. In real time the runner's summary, its problems beyond 1 % (degraded), the report in
    ``run_dir / realtime.json``; in lockstep nothing unless the recorder lost messages."""
    report = run_report(graph, reported)
    if graph.mode == "lockstep":
        lost = [f"{t}: sent {c.sent}, recorded {c.recorded}" for t, c in report.topics.items() if c.lost]
        return [], f"the recorder lost {report.lost} messages ({', '.join(lost)})" if lost else None
    (run_dir / "realtime.json").write_text(json.dumps(report.as_dict(), indent=1))
    problems = report.problems()
    if reported[graph.plant_process].realtime is None:
        problems.insert(0, "the plant reported no timing")
    short = "degraded real-time run: " + "; ".join(problems) if problems else None
    return [f"real time: {report.summary()}"], short


def reserve_domain() -> DomainClaim | None:
    """Hold the user's ROS domain while ``up`` runs, so that a ``gimbal-ws run``, ``paper`` or test
    session on this machine (which claim private domains in FIRST_DOMAIN..LAST_DOMAIN) picks another
    one instead of joining this graph. None when whoever started ``up`` holds it already (a test, a
    benchmark: isolated_env says so); a UserError when another process does."""
    domain = os.environ.get("ROS_DOMAIN_ID", "") or "0"
    if not domain.isdigit() or os.environ.get(CLAIMED_ENV) == domain:
        return None
    claim = hold_domain(int(domain))
    if claim is None:
        raise UserError(
            f"ROS domain {domain} is in use by another gimbal-ws up, run or test session on this"
            " machine (its nodes would join this graph): choose another ROS_DOMAIN_ID"
        )
    return claim
