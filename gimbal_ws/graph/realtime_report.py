"""What a realtime run really did: per topic the messages expected, sent and recorded, the plant's
overruns, how late its ticks woke (lateness: a tick's wake-up minus its absolute deadline on the
steady clock, start + k * dt) and how long a step's sample took to come back as its voltage
command (latency: the plant's output of step k to the controllers' voltage of step k at the plant,
the gyro and controller hops between), each as p50/p99/max in µs, and whether the run was degraded.

A realtime run is not repeatable and on a loaded machine messages are lost (the recorder's reader
fell behind a keep-last writer) or never sent (a node's timer fell behind), and the plant's ticks
come late. None of that fails the run, but it must not pass silently either: the run is *degraded*
when more than ``DEGRADED_FRACTION`` (1 %) of any loop topic's messages were lost or not sent, when
more than 1 % of the plant's ticks overran (came more than one period late), or when the plant took
more than 1 % longer than real time for its simulated duration. The runner prints the report's
summary and problems in the summary table, writes the report to ``logs/<run>/realtime.json`` and
the plant's timing (``closing_metadata``) to the recording's metadata (record ``realtime``), and
the batch keeps it in the run's outcome; ``gimbal-ws up SCENARIO`` prints the same summary and
problems as it ends (``gimbal_ws.live.up``). Without a recorder (``up`` without ``--record``)
nothing can be lost: the report counts what was not sent.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

DEGRADED_FRACTION = 0.01


@dataclass
class TopicCounts:
    expected: int  # what the topic's publishers would send in the run's duration at their rate
    sent: int  # what they counted as published
    recorded: int | None  # what the recorder wrote (None: nothing recorded the run)

    @property
    def lost(self) -> int:
        return 0 if self.recorded is None else max(0, self.sent - self.recorded)

    @property
    def unsent(self) -> int:
        return max(0, self.expected - self.sent)


@dataclass
class RealtimeReport:
    sim_s: float
    topics: dict[str, TopicCounts] = field(default_factory=dict)
    ticks: int = 0  # the plant's control ticks
    overruns: int = 0  # ticks that woke more than one period after their deadline
    plant_wall_s: float | None = None  # wall time the plant took for sim_s simulated seconds
    lateness_us: dict[str, float] = field(default_factory=dict)  # p50, p99, max
    latency_us: dict[str, float] = field(default_factory=dict)  # p50, p99, max
    scheduling: str | None = None  # the plant's process's policy ("SCHED_FIFO 50", "normal: ...")

    @property
    def unsent(self) -> int:
        return sum(c.unsent for c in self.topics.values())

    @property
    def lost(self) -> int:
        return sum(c.lost for c in self.topics.values())

    @property
    def recording(self) -> bool:
        """Whether a recorder's counts are in the report (else nothing could be lost)."""
        return any(c.recorded is not None for c in self.topics.values())

    def summary(self) -> str:
        """One phrase: the plant's scheduling policy, its time, overruns, lateness and latency,
        messages not sent and lost."""
        parts = [self.scheduling] if self.scheduling else []
        if self.plant_wall_s is not None:
            parts.append(f"plant {self.plant_wall_s:.2f} s for {self.sim_s:g} s")
        if self.ticks:
            parts.append(
                f"{self.overruns} of {self.ticks} ticks overran ({100 * self.overruns / self.ticks:.1f} %)"
            )
        for what, figures in (("lateness", self.lateness_us), ("sample to command", self.latency_us)):
            if figures:
                parts.append(f"{what} " + " / ".join(f"{q} {format_us(v)}" for q, v in figures.items()))
        parts.append(f"{self.unsent} messages not sent" + (f", {self.lost} lost" if self.recording else ""))
        return ", ".join(parts)

    def timing(self) -> dict[str, str]:
        """The plant's part, as a recording's metadata record (string values)."""
        out = {"ticks": str(self.ticks), "overruns": str(self.overruns)}
        if self.scheduling:
            out["scheduling"] = self.scheduling
        if self.plant_wall_s is not None:
            out["plant_wall_s"] = f"{self.plant_wall_s:.6f}"
        for what, figures in (("lateness", self.lateness_us), ("latency", self.latency_us)):
            out.update({f"{what}_{q}_us": f"{v:.1f}" for q, v in figures.items()})
        return out

    def problems(self) -> list[str]:
        """Each way the run fell short of real time by more than DEGRADED_FRACTION, one phrase each."""
        out = []
        for topic, c in sorted(self.topics.items()):
            if c.sent and c.lost > DEGRADED_FRACTION * c.sent:
                out.append(f"{topic} {100 * c.lost / c.sent:.1f} % lost ({c.recorded} of {c.sent} recorded)")
            if c.expected and c.unsent > DEGRADED_FRACTION * c.expected:
                out.append(f"{topic} {100 * c.unsent / c.expected:.1f} % not sent ({c.sent} of {c.expected})")
        if self.ticks and self.overruns > DEGRADED_FRACTION * self.ticks:
            share = 100 * self.overruns / self.ticks
            out.append(f"plant overran {self.overruns} of {self.ticks} ticks ({share:.1f} %)")
        if self.plant_wall_s is not None and self.plant_wall_s > (1 + DEGRADED_FRACTION) * self.sim_s:
            out.append(f"plant took {self.plant_wall_s:.2f} s for {self.sim_s:g} s")
        return out

    @property
    def degraded(self) -> bool:
        return bool(self.problems())

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        for topic, c in self.topics.items():
            d["topics"][topic].update(lost=c.lost, unsent=c.unsent)
        d["degraded"] = self.degraded
        d["problems"] = self.problems()
        return d


QUANTILES = ("p50", "p99", "max")


def format_us(us: float) -> str:
    """A duration in µs as a reader takes it in: µs below a millisecond, else ms."""
    return f"{us:.0f} µs" if us < 1000 else f"{us / 1000:.1f} ms"


def build_report(
    sim_s: float,
    expected: dict[str, int],
    sent: Mapping[str, int],
    recorded: Mapping[str, int] | None,
    plant: Mapping[str, Any],
) -> RealtimeReport:
    """``expected``: per loop topic, what a complete run publishes (the lockstep counts, which are
    the rates times the duration); ``sent``: the publishers' own counts (``total_sent``);
    ``recorded``: the recorder's (None: no recorder); ``plant``: the plant's own GIMBAL_REALTIME
    report (its fields: ``protocol.Realtime``)."""
    report = RealtimeReport(sim_s=sim_s)
    for topic in sorted(set(expected) | set(sent)):
        if topic == "/diagnostics":  # on wall-clock timers in realtime: not a loop topic
            continue
        wrote = None if recorded is None else recorded.get(topic, 0)
        report.topics[topic] = TopicCounts(expected.get(topic, 0), sent.get(topic, 0), wrote)
    report.ticks = int(plant.get("ticks", 0))
    report.overruns = int(plant.get("overruns", 0))
    report.plant_wall_s = plant.get("wall_s")
    report.scheduling = plant.get("scheduling")
    for what, figures in (("lateness", report.lateness_us), ("latency", report.latency_us)):
        for q in QUANTILES:
            value = plant.get(f"{what}_{q}_us")
            if value is not None:
                figures[q] = float(value)
    return report


def total_sent(counts: Iterable[Mapping[str, int]]) -> dict[str, int]:
    """Per topic, what every process of the run reported as published (``protocol.Sent``)."""
    out: dict[str, int] = {}
    for one in counts:
        for topic, n in one.items():
            out[topic] = out.get(topic, 0) + n
    return out


def closing_metadata(sim_s: float, plant: Mapping[str, Any]) -> dict[str, dict[str, str]]:
    """The recording's metadata known only once the plant is done (record ``realtime``: its
    ``timing``), which the runner and ``up`` hand their recorder before they stop it (the
    recorder's ``--closing-metadata-json``)."""
    return {"realtime": build_report(sim_s, {}, {}, None, plant).timing()}
