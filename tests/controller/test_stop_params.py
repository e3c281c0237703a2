"""The deadman's stop's parameters, checked when they are set: the stop decelerations bounded
below and named, a maximum speed its stop deceleration cannot stop within ``STOP_WITHIN``
refused naming both, the operator timeouts ordered, and every safety limit and maximum speed
set at start only. The stop itself: ``test_deadman``."""

from __future__ import annotations

import math

import pytest

from controller.deadman import (
    DECELERATION_RANGE,
    STOP_WITHIN,
    YAW_DECELERATION_RANGE,
    StopParams,
)
from controller.errors import ParameterError
from controller.params import (
    START_ONLY,
    ControllerParams,
    start_only_keys,
    with_overrides,
)


def test_the_stop_decelerations_are_bounded_below_and_named():
    assert DECELERATION_RANGE[0] >= 0.5 and YAW_DECELERATION_RANGE[0] >= 0.5
    with pytest.raises(ParameterError, match=r"stop.deceleration = 0.01 m/s²: allowed \[0.5, 5"):
        with_overrides(ControllerParams(), {"stop.deceleration": 0.01})
    with pytest.raises(ParameterError, match=r"stop.yaw_deceleration = 0.4 rad/s²: allowed"):
        StopParams(yaw_deceleration=0.4)
    with pytest.raises(ParameterError, match="stop.deceleration = nan"):
        StopParams(deceleration=math.nan)


@pytest.mark.parametrize(
    ("overrides", "speed_key", "decel_key"),
    [
        ({"base.max_velocity": [1.5, 0.3, 0.4]}, "base.max_velocity[0]", "stop.deceleration"),
        ({"base.max_velocity": [0.3, 0.6, 0.4]}, "base.max_velocity[1]", "stop.deceleration"),
        ({"base.max_velocity": [0.3, 0.3, 1.2]}, "base.max_velocity[2]", "stop.yaw_deceleration"),
        ({"tool_max_speed": 0.5, "stop.deceleration": 0.9}, "tool_max_speed", "stop.deceleration"),
        # The same stop takes longer in periods of 50 ms: 0.3 m/s at 0.7 m/s² is 0.43 s > 0.4 s.
        ({"dt": 0.05, "stop.deceleration": 0.7}, "base.max_velocity[0]", "stop.deceleration"),
    ],
)
def test_a_speed_its_stop_deceleration_cannot_stop_in_time_is_refused_naming_both(
    overrides, speed_key, decel_key
):
    with pytest.raises(ParameterError) as refused:
        with_overrides(ControllerParams(), overrides)
    text = str(refused.value)
    assert speed_key in text and decel_key in text and "allowed at most" in text, text


def test_the_fastest_speeds_are_accepted_with_a_stop_deceleration_that_stops_them_in_time():
    p = with_overrides(
        ControllerParams(),
        {
            "base.max_velocity": [1.5, 1.5, 1.5],
            "tool_max_speed": 0.5,
            "stop.deceleration": 3.03,
            "stop.yaw_deceleration": 3.03,
        },
    )
    assert max(p.base.max_velocity) / p.stop.deceleration <= STOP_WITHIN - 2 * p.dt


def test_operator_lost_after_must_outlast_the_operator_timeout():
    assert ControllerParams().operator_lost_after == 1.0
    for bad in (0.2, 0.1, 10.5, math.inf):
        with pytest.raises(ParameterError, match="operator_lost_after"):
            ControllerParams(operator_lost_after=bad)
    with pytest.raises(ParameterError, match=r"operator_lost_after = 1.0 s: allowed \(operator"):
        ControllerParams(operator_timeout=1.0)


def test_every_safety_limit_and_maximum_speed_is_set_at_start_only():
    speeds = {
        "tool_max_speed",
        "base.max_velocity",
        "contact.approach_speed",
        "contact.retract_speed",
        "admittance.max_speed",
        "alignment.max_rate",
    }
    deadman = {"operator_timeout", "operator_lost_after", "stop.deceleration"}
    assert speeds | deadman | {"stop.yaw_deceleration", "contact.force_limit", "dt"} <= set(
        START_ONLY
    )
    params = ControllerParams()
    for key in START_ONLY:  # each names a parameter that exists
        value: object = params
        for part in key.split("."):
            value = getattr(value, part)


def test_a_table_value_names_the_start_only_keys_inside_it():
    assert start_only_keys({"contact": {"force_limit": 200.0}}) == ["contact.force_limit"]
    assert start_only_keys({"stop": {"deceleration": 0.5}, "force_setpoint": 20.0}) == [
        "stop.deceleration"
    ]
    assert start_only_keys({"base": {"normal_speed_limit": 0.01}}) == []
    assert start_only_keys(["base.max_velocity", "admittance.mass"]) == ["base.max_velocity"]


def test_a_table_for_a_section_changes_only_the_keys_it_names():
    """Not the section's defaults: a running change of ``base.normal_speed_limit`` as a table
    must not put back the ``base.max_velocity`` the start set."""
    start = with_overrides(ControllerParams(), {"base.max_velocity": [0.1, 0.1, 0.1]})
    changed = with_overrides(start, {"base": {"normal_speed_limit": 0.01}})
    assert changed.base.max_velocity == (0.1, 0.1, 0.1)
    assert changed.base.normal_speed_limit == 0.01
    with pytest.raises(ParameterError, match="unknown parameter 'base.no_such'"):
        with_overrides(start, {"base": {"no_such": 1.0}})
