"""One process of a graph run (a node, the recorder, or the composed graph): a
``gimbal_ws.common.process.Process`` with its reports (``gimbal_common.protocol``, off its stdout)
and its log, which holds the reports beside the process's own output."""

from __future__ import annotations

import queue
import threading
from pathlib import Path

from gimbal_common import protocol
from gimbal_ws.common import process
from gimbal_ws.graph.pinning import pin
from gimbal_ws.graph.spawner import Spawner


class Reported:
    """What a process reported of its run (the runner's node processes, ``up``'s): ``sent`` (its
    publishers' counts), ``recorded`` and ``drained`` (a recorder's counts, once it takes nothing
    more), ``realtime`` (the plant's ticks, overruns and jitter)."""

    def __init__(self) -> None:
        self.sent: dict[str, int] = {}
        self.recorded: dict[str, int] = {}
        self.realtime: protocol.Realtime | None = None
        self.drained = threading.Event()  # a recorder's counts came: it takes nothing more

    def take(self, report: protocol.Message | None) -> bool:
        """Keep ``report`` if it is one of those; False for any other (or None)."""
        if isinstance(report, protocol.Sent):
            for topic, n in report.sent.items():
                self.sent[topic] = self.sent.get(topic, 0) + n
        elif isinstance(report, protocol.Recorded):
            self.recorded = report.counts
            self.drained.set()
        elif isinstance(report, protocol.Realtime):
            self.realtime = report
        else:
            return False
        return True

    def read(self, reports: protocol.Channel) -> None:
        """Keep what the process reports on ``reports`` until it exits (the rest is dropped)."""
        for report in reports.reports():
            self.take(report)


class NodeProcess(process.Process, Reported):
    """``popen``: a ``subprocess.Popen`` or a ``spawner.ForkedProcess`` (``launch``). What it
    reports is kept (``Reported``); any other report goes to ``lines`` as (name, report)."""

    def __init__(self, name: str, popen, reports: protocol.Channel, log: Path, lines: queue.Queue) -> None:
        process.Process.__init__(self, name, popen)
        Reported.__init__(self)
        self.log_path = log
        # Appending: a forked child opens the same file itself (O_APPEND too), a started one
        # inherits this descriptor; either way the runner's lines and the node's never overwrite.
        self.log = open(log, "a", buffering=1)  # noqa: SIM115 (closed in close()); line-buffered: tail -f
        self.reports = reports
        self.read_with(self._pump, lines)

    @classmethod
    def launch(
        cls,
        name: str,
        argv: list[str],
        env: dict[str, str],
        log: Path,
        lines: queue.Queue,
        cpus: set[int] | None = None,
        server: Spawner | None = None,
    ) -> NodeProcess:
        """Run ``argv`` as a process of its own: forked by ``server`` (``gimbal_ws.graph.spawner``,
        which has imported what it needs), else started afresh (exec)."""
        log.write_text("")
        if server is not None:
            popen, reports = server.spawn(name, argv, env, log, cpus)
            return cls(name, popen, reports, log, lines)
        reports = protocol.Channel()  # the node's reports, off its stdout
        with open(log, "a", buffering=1) as out:  # appending, as the runner's own lines (__init__)
            try:
                popen = process.start(argv, {**env, **reports.env}, stdout=out, pass_fds=reports.pass_fds)
            finally:
                reports.started()
        if cpus:
            pin(popen.pid, cpus)
        return cls(name, popen, reports, log, lines)

    def _pump(self, lines: queue.Queue) -> None:
        for line in self.reports.lines():
            self.log.write(line)  # the log keeps the reports beside the node's own output
            report = protocol.parse(line)
            if report is not None and not self.take(report):
                lines.put((self.name, report))

    def log_lines(self) -> list[str]:
        """Its log so far (empty if it cannot be read)."""
        self.log.flush()
        try:
            return self.log_path.read_text(errors="replace").splitlines()
        except OSError:
            return []

    def tail(self, n: int = 5) -> str:
        return " | ".join("\n".join(self.log_lines()).strip().splitlines()[-n:])

    def close(self) -> None:
        self.log.close()
