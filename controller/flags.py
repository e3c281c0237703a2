"""The diagnostic flags of the surface tracker: the one home of their names.

A flag says that a limit or a reaction acted on this tick's command (``Diagnostics.flags``).
Members are strings (a ``StrEnum``): they compare, hash and serialize as their values, which are
the names on the wire and in the run log.

The order of the members is the order of the run log's flag bits (``analysis.run_log.FLAGS``,
bit i for the i-th member): recordings store those bits, so a new flag goes at the end and none
is ever reordered or removed.
"""

from __future__ import annotations

from enum import StrEnum


class Flag(StrEnum):
    DAMPING_ACTIVE = "damping_active"  # the solve's damping λ is on (eq. 4)
    NEAR_SINGULARITY = "near_singularity"  # raised with damping_active
    BASE_SATURATED = "base_saturated"  # the operator's base command was clipped (13)
    BASE_SCALED = "base_scaled"  # the base command was scaled for its normal speed (14) or reach
    BASE_ACCEL_LIMITED = "base_accel_limited"  # the base command's acceleration limit (15)
    JOINT_NEAR_LIMIT = "joint_near_limit"  # an arm joint's weight was raised near its limit (6)
    ARM_SPEED_LIMITED = "arm_speed_limited"  # the arm's joint rates were scaled to their limits
    WORKSPACE_EDGE = "workspace_edge"  # the arm's manipulability is below manipulability_warn
    FORCE_LIMIT = "force_limit"  # a fault is latched, not yet stopped (the protective retract)
    STALE_INPUT = "stale_input"  # no operator input within operator_timeout
    CONTACT_LOST = "contact_lost"  # in contact, the pressing force fell below loss_force
    DEXTERITY_ASSIST = "dexterity_assist"  # the dexterity assistant changed the base command
    TOOL_REACH_LIMITED = "tool_reach_limited"  # the tool's command was cut at the arm's reach
    EDGE_HOLD = "edge_hold"  # the alignment holds the tool's orientation over an edge


__all__ = ["Flag"]
