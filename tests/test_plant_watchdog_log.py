"""The logs of lapses in the realtime nodes' inputs: waiting for the first command is no warning (a
plant started by hand before its controller); a lapse longer than a second is logged when it happens
and when it ends; brief ones (a watchdog trip, a stale gyro stretch) only as a digest, so a graph
whose inputs keep coming logs nothing between its start and stop."""

from __future__ import annotations

from types import SimpleNamespace

from gimbal_common.ros.hygiene import LapseLog, StalenessWatch
from gimbal_plant.ros.realtime_stepping import RealtimeStepping
from gimbal_plant.watchdog import Watchdog


class _Logger:
    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def info(self, text: str, **_: object) -> None:
        self.lines.append(("info", text))

    def warn(self, text: str, **_: object) -> None:
        self.lines.append(("warn", text))


def _plant(logger: _Logger, periods: int = 20):
    node = SimpleNamespace(
        k=0,
        dt_ns=1_000_000,
        watchdog_periods=periods,
        get_logger=lambda: logger,
        diagnostics_event=lambda _t: None,
    )
    rt = RealtimeStepping.__new__(RealtimeStepping)  # only the watchdog's part of a realtime plant
    rt.node, rt.watchdog = node, Watchdog(["azimuth", "elevation"], periods)
    rt.lapses = LapseLog(node, "watchdog: no valid voltage", "applying 0 V")
    return node, rt


def _drive(node, rt, fed_at: dict[int, list[str]], steps: int) -> None:
    for k in range(steps):
        node.k = k
        if fed_at.get(k):
            rt.watchdog.feed(fed_at[k], k)
        rt._watch_voltages()


def test_the_first_wait_is_info_a_brief_trip_only_in_the_digest_at_the_end() -> None:
    logger = _Logger()
    node, rt = _plant(logger)
    _drive(node, rt, {30: ["azimuth", "elevation"], 61: ["azimuth", "elevation"]}, 62)  # starved 51..60
    assert logger.lines == [
        ("info", "watchdog: no voltage command yet for azimuth, elevation; applying 0 V until one arrives"),
        ("info", "watchdog: voltage commands arrived"),
    ]
    rt.lapses.close()
    assert logger.lines[2:] == [
        (
            "warn",
            "watchdog: no valid voltage: 1 brief lapse before the end (longest 30.0 ms):"
            " applying 0 V during each",
        )
    ]
    assert rt.watchdog.trips == 2  # one per joint


def test_a_long_loss_of_commands_is_logged_when_it_reaches_a_second_and_when_it_ends() -> None:
    logger = _Logger()
    node, rt = _plant(logger)
    _drive(node, rt, {0: ["azimuth", "elevation"], 1500: ["azimuth", "elevation"]}, 1501)
    assert logger.lines == [
        ("warn", "watchdog: no valid voltage (azimuth, elevation) for 1000 ms: applying 0 V until it ends"),
        ("info", "watchdog: no valid voltage: over after 1499 ms"),
    ]
    rt.lapses.close()
    assert len(logger.lines) == 2  # no brief lapse to digest


def test_brief_stale_gyro_stretches_log_nothing_until_the_digest() -> None:
    logger = _Logger()
    node = SimpleNamespace(get_logger=lambda: logger)
    watch = StalenessWatch(node, "gyro sample", 5, 1_000_000, "skipping it, holding the integrators")
    for age_ms in (1, 2, 7, 8, 1, 9, 1):  # two stale stretches, 8 and 9 ms
        watch.judge(age_ms * 1_000_000)
    assert logger.lines == [] and watch.stale_samples == 3
    watch.close()
    assert logger.lines == [
        (
            "warn",
            "gyro sample stale: 2 brief lapses before the end (longest 9.0 ms):"
            " skipping it, holding the integrators during each",
        )
    ]
