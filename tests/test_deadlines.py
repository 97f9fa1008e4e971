"""Real-time ticks on absolute deadlines (gimbal_common.deadlines): which are due, how late they were."""

from __future__ import annotations

from gimbal_common.deadlines import Deadlines, Durations, wait_until

MS = 1_000_000


def test_ticks_are_due_on_the_grid_of_the_start_whatever_came_late():
    d = Deadlines(start_ns=5 * MS, period_ns=MS)
    assert d.deadline(0) == 5 * MS and d.deadline(3) == 8 * MS
    assert d.due(5 * MS - 1) == 0 and d.due(5 * MS + MS - 1) == 0 and d.due(6 * MS) == 1
    # woken 3.5 periods late: three ticks are due at once (an rcl timer fires once and skips two)
    assert d.due(9 * MS + MS // 2) == 4
    # a late tick does not move the grid: tick 10 is due at start + 10 periods
    assert d.due(15 * MS) == 10


def test_durations_give_p50_p99_max_in_microseconds_with_bounded_memory():
    t = Durations()
    assert t.summary_us() == {}
    for i in range(1000):
        t.add(10_000 + i)  # 10.000 .. 10.999 µs: one bucket
    t.add(2_500_000)  # one 2.5 ms
    t.add(-5)  # a clock read before its deadline counts as on time
    s = t.summary_us()
    assert s["p50"] == 10.0 and s["p99"] == 10.0 and s["max"] == 2500.0
    assert len(t.counts) == 3 and t.n == 1002


def test_a_tick_woken_early_waits_to_its_deadline_and_no_longer():
    d = Deadlines.early(first_wake_ns=10 * MS, period_ns=MS, margin_ns=MS // 4)
    assert d.deadline(1) == 10 * MS + MS // 4 and d.deadline(2) == 11 * MS + MS // 4  # each wake + margin
    assert Deadlines.early(10 * MS, MS, 0).deadline(1) == 10 * MS  # margin 0: on the wake-up
    now = iter(range(10 * MS, 20 * MS, 7_000))  # a clock read every 7 µs
    assert wait_until(d.deadline(1), next(now), lambda: next(now)) == 10 * MS + 252_000  # 1st read past
    late = 10 * MS + MS // 2
    assert wait_until(d.deadline(1), late, lambda: 1 / 0) == late  # already past: no clock read, no wait


def test_a_node_on_the_plants_clock_serves_the_plants_steps_from_step_0():
    # first tick 5 periods into the plant's run (the runner's runs): steps 0..5 are due, on the plant's grid
    d = Deadlines.following(first_tick_ns=5 * MS + 300, period_ns=MS)
    assert d.start_ns == 0 and d.due(5 * MS + 300) == 5 and d.deadline(7) == 7 * MS
    # started against a plant long running (or on the wall clock): its own grid from its first tick
    late = Deadlines.following(first_tick_ns=1234 * 10**9, period_ns=MS)
    assert late.start_ns == 1234 * 10**9 and late.due(1234 * 10**9) == 0


def test_the_next_tick_starts_now_if_due_at_its_deadline_if_within_the_margin_else_later():
    d = Deadlines(start_ns=0, period_ns=MS)
    assert d.start_of(3, 3 * MS + 5, MS // 4) == 3 * MS + 5  # overdue: at once
    assert d.start_of(3, 3 * MS - MS // 4, MS // 4) == 3 * MS  # within the margin: at its deadline
    assert d.start_of(3, 3 * MS - MS // 4 - 1, MS // 4) is None  # further: a later wake-up's
    assert d.start_of(3, 3 * MS - 1, 0) is None  # margin 0: only once due
