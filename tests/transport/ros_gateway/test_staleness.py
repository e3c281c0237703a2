"""The feedback staleness rule: older than a time threshold *and* no new sample for N reads, on
receive times; synthetic clocks, so every case is exact."""

from __future__ import annotations

import pytest

from transport.ros_gateway.config import RosRobotConfig
from transport.ros_gateway.staleness import Latest, StaleRule

PERIOD = 0.002  # 500 Hz
DEFAULT = StaleRule(RosRobotConfig().stale_after, RosRobotConfig().stale_ticks)


def _read(slot: Latest, rule: StaleRule, now: float) -> bool:
    slot.tick()
    return rule.stale(slot, now)


def _healthy(slot: Latest, start: float, ticks: int) -> float:
    """A sample before every read for ``ticks`` periods; returns the time after them."""
    now = start
    for _ in range(ticks):
        slot.store(0.0, now)
        assert not _read(slot, DEFAULT, now)
        now += PERIOD
    return now


def test_defaults_are_50_ms_and_10_ticks() -> None:
    assert (DEFAULT.after, DEFAULT.ticks) == (0.050, 10)


def test_a_stream_that_stops_trips_after_the_time_threshold_and_not_before() -> None:
    slot = Latest()
    now = _healthy(slot, 0.0, 100)
    last = slot.arrived
    tripped_at = None
    while tripped_at is None and now < 1.0:
        if _read(slot, DEFAULT, now):
            tripped_at = now
        now += PERIOD
    assert tripped_at is not None
    # the first read past 50 ms trips (10 ticks were idle long before): within one period
    assert DEFAULT.after < tripped_at - last <= DEFAULT.after + PERIOD + 1e-9
    assert slot.idle_reads in (25, 26)


def test_a_whole_process_stall_does_not_trip_when_the_queued_samples_come_next_tick() -> None:
    slot = Latest()
    now = _healthy(slot, 0.0, 100)
    now += 0.200  # nothing ran for 200 ms: neither the loop nor the receiving thread
    assert not _read(slot, DEFAULT, now)  # 200 ms old, but only one idle read
    slot.store(0.0, now + 0.0001)  # the queued samples are delivered
    now += PERIOD
    assert not _read(slot, DEFAULT, now) and slot.idle_reads == 0


def test_a_late_loop_finding_one_new_sample_is_no_fault() -> None:
    slot = Latest()
    now = _healthy(slot, 0.0, 100)
    for _ in range(20):  # the loop overruns: one read every 30 ms, a new sample each time
        now += 0.030
        slot.store(0.0, now - 0.025)
        assert not _read(slot, DEFAULT, now)


def test_idle_reads_alone_do_not_trip_while_samples_are_recent() -> None:
    slot = Latest()
    now = _healthy(slot, 0.0, 100)
    last = slot.arrived
    for _ in range(20):  # the loop ticks fast (a burst) with no sample for 20 reads
        now += 0.001
        assert not _read(slot, DEFAULT, now)
    assert slot.idle_reads == 20 and now - last < DEFAULT.after


def test_silences_shorter_than_the_threshold_never_trip() -> None:
    slot = Latest()
    now = _healthy(slot, 0.0, 10)
    for gap_ms in (10, 20, 30, 40, 48):  # sender hiccups as measured on a loaded machine
        for _ in range(gap_ms // 2):
            assert not _read(slot, DEFAULT, now)
            now += PERIOD
        now = _healthy(slot, now, 5)


def test_odometry_rule_is_time_alone() -> None:
    rule = StaleRule(RosRobotConfig().odom_stale_after, 0)
    slot = Latest()
    slot.store(0.0, 0.0)
    slot.tick()
    assert not rule.stale(slot, 0.100)
    assert rule.stale(slot, 0.1001)


def test_rule_describes_the_stream_age_and_limits() -> None:
    slot = Latest()
    slot.store(0.0, 1.0)
    for _ in range(12):
        slot.tick()
    text = DEFAULT.describe("wrench (force_torque_sensor_broadcaster/wrench)", slot, 1.0625)
    assert text == (
        "wrench (force_torque_sensor_broadcaster/wrench) stale: no new sample for 62.5 ms and "
        "11 ticks (allowed 50 ms or 10 ticks)"
    )


def test_rule_refuses_a_non_positive_threshold() -> None:
    with pytest.raises(ValueError, match="allowed after > 0"):
        StaleRule(0.0, 5)
