"""The realtime controller's gyro timeout is burst-aware (gimbal_common.ros.hygiene.StalenessWatch
with the steady clock): a plant catching up on late ticks sends its samples in a burst, ahead of
the gyro's answers; in plant samples alone the gyro aged by the whole burst and the controller
withheld commands of a gyro that was on time. Stale is older than the limit both in simulation
time and on the steady clock."""

from __future__ import annotations

from types import SimpleNamespace

from gimbal_common.ros.hygiene import StalenessWatch

MS = 1_000_000
LIMIT = 5  # periods (the controller's gyro_timeout_periods)


class _Logger:
    def info(self, *_a, **_k) -> None: ...

    def warn(self, *_a, **_k) -> None: ...


def _watch() -> StalenessWatch:
    node = SimpleNamespace(get_logger=_Logger)
    return StalenessWatch(node, "gyro sample", LIMIT, MS, "skipping this sample")


def _answered(watch: StalenessWatch, samples: list[tuple[int, int]]) -> list[bool]:
    """Which plant samples (stamp, steady arrival) a controller answers, the gyro last seen at 0."""
    watch.arrived(0, 0)
    return [watch.fresh(stamp, steady) for stamp, steady in samples]


def test_a_burst_of_plant_samples_catching_up_does_not_make_the_gyro_stale():
    # the plant, 12 ms late, catches up: samples 1..12 arrive within 0.3 ms of steady time
    burst = [(k * MS, 1 * MS + k * 25_000) for k in range(1, 13)]
    watch = _watch()
    assert all(_answered(watch, burst)) and watch.stale_samples == 0
    # in plant samples alone (the rule before): the samples past the limit were withheld
    alone = _watch()
    alone.arrived(0)
    assert [alone.fresh(stamp) for stamp, _ in burst].count(False) == 12 - LIMIT


def test_a_silent_gyro_is_stale_after_the_limit_in_both_clocks():
    on_time = [(k * MS, k * MS) for k in range(1, 11)]  # the plant on time, no gyro sample
    fresh = _answered(_watch(), on_time)
    assert fresh == [True] * LIMIT + [False] * (10 - LIMIT)


def test_a_late_plant_ages_nothing():
    late = [(1 * MS, 40 * MS), (2 * MS, 80 * MS)]  # samples 1, 2 long after the gyro on the steady clock
    assert _answered(_watch(), late) == [True, True]


def test_a_stall_of_the_whole_process_gives_the_gyro_its_turn_after_it():
    watch = _watch()
    watch.arrived(0, 0)
    assert watch.fresh(1 * MS, 1 * MS)
    # nothing ran for 9 ms (the process descheduled), then the plant catches up in a burst
    after = [(k * MS, 10 * MS + k * 20_000) for k in range(2, 12)]
    assert all(watch.fresh(stamp, steady) for stamp, steady in after)
    # and a gyro that stays silent after it, the plant on time again, is stale past the limit
    end = 10 * MS + 11 * 20_000
    on_time = [watch.fresh((11 + n) * MS, end + n * MS) for n in range(1, LIMIT + 2)]
    assert all(on_time[: LIMIT - 1]) and not any(on_time[LIMIT:])  # stale LIMIT periods after it


def test_samples_a_little_late_do_not_keep_a_silent_gyro_fresh():
    # the plant's samples 1.3 periods apart (a loaded machine), the gyro silent (a dropout)
    samples = [(k * MS, k * 1_300_000) for k in range(1, 11)]
    fresh = _answered(_watch(), samples)
    assert fresh[0] and not any(fresh[LIMIT:])
