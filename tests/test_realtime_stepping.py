"""The real-time plant's ticks (gimbal_plant.ros.realtime_stepping) against rcl's timer: a wake-up
that came a period late puts no later tick off its deadline."""

from __future__ import annotations

from types import SimpleNamespace

from gimbal_common.deadlines import Deadlines
from gimbal_plant.ros.realtime_stepping import FIRST_TICK_AFTER_NS, RealtimeStepping

US = 1_000
PERIOD, MARGIN, WAKE_LATE = 1000 * US, 150 * US, 60 * US  # the timer's wake-up: 60 µs after its time


class Clock:
    """A steady clock that moves 5 µs at each read (so a wait ends) and as a step works."""

    def __init__(self, t: int) -> None:
        self.t = t

    def __call__(self) -> int:
        self.t += 5 * US
        return self.t


def run_ticks(n: int, late_wake: int, late_by: int) -> list[int]:
    """Each tick's lateness (µs) when the timer (rcl's: on the grid of its first wake-up, skipping
    the periods its callback missed) wakes ``WAKE_LATE`` after its time, the ``late_wake``-th
    wake-up ``late_by`` later still."""
    first_wake = 10 * PERIOD
    clock = Clock(first_wake)
    node = SimpleNamespace(
        done=False, k=0, n_steps=0, wake_margin_ns=MARGIN, diagnostics_after_step=lambda: None
    )
    stepping = RealtimeStepping.__new__(RealtimeStepping)
    stepping.node, stepping.clock = node, clock
    stepping.deadlines = Deadlines.early(first_wake, PERIOD, MARGIN)
    stepping.last_progress_ns = 1 << 62  # no progress report
    lateness: list[int] = []

    def step(now_ns: int) -> None:
        lateness.append((now_ns - stepping.deadlines.deadline(node.k + 1)) // US)
        node.k += 1
        clock.t += 120 * US  # the step's work

    stepping._step = step
    next_call, wakes = first_wake, 0
    while node.k < n:
        wakes += 1
        clock.t = max(clock.t, next_call + WAKE_LATE + (late_by if wakes == late_wake else 0))
        next_call += PERIOD * ((clock.t - next_call) // PERIOD + 1)  # rcl_timer_call: the next time to come
        stepping._tick()
    return lateness


def test_ticks_on_time_wait_from_their_early_wake_up_to_their_deadline():
    assert run_ticks(20, late_wake=0, late_by=0) == [0] * 20


def test_a_wake_up_a_period_late_makes_its_tick_late_and_no_later_one():
    lateness = run_ticks(20, late_wake=5, late_by=PERIOD)  # after the next one's wake-up time
    assert lateness[:4] == [0] * 4 and lateness[4] >= (PERIOD - MARGIN) // US  # its own tick
    # the next: due while the late one worked, done at once; every later one at its deadline
    assert lateness[5] < 100 and lateness[6:] == [0] * 14


def test_a_stall_of_several_periods_is_caught_up_at_once_then_back_on_the_grid():
    lateness = run_ticks(20, late_wake=5, late_by=3 * PERIOD + PERIOD // 2)
    assert all(x > 0 for x in lateness[4:8]) and lateness[8:] == [0] * 12


def test_tick_1_waits_for_step_0_through_the_graph_on_the_timers_grid():
    clock = Clock(10 * PERIOD)
    published: list[int] = []
    node = SimpleNamespace(
        k=0,
        dt=PERIOD / 1e9,
        dt_ns=PERIOD,
        wake_margin_ns=MARGIN,
        realtime_priority=50,
        base=None,
        enter_realtime=lambda _priority: "SCHED_FIFO 50",
        create_timer=lambda *_a, **_k: SimpleNamespace(
            timer_period_ns=PERIOD, time_until_next_call=lambda: PERIOD - 7 * US
        ),
        publish_outputs=lambda _base: published.append(node.k),
    )
    stepping = RealtimeStepping.__new__(RealtimeStepping)
    stepping.node, stepping.clock, stepping.sent_at = node, clock, [None] * 8
    started = clock.t
    stepping._start()
    first_wake = stepping.deadlines.deadline(1) - MARGIN
    assert published == [0]  # step 0's outputs at once
    assert first_wake - started >= FIRST_TICK_AFTER_NS  # tick 1 after they went through the graph
    assert (first_wake - (started + 5 * US + PERIOD - 7 * US)) % PERIOD == 0  # on the timer's wake-ups
