"""An edge is not a curve: the torque alignment (8) holds the tool's orientation while the pad
rides over a step's edge.

A dome pad of radius R that meets a step's edge touches it on its side: the contact force, and
so the torque (8) drives to zero, points from the edge to the dome's centre, up to
acos(1 − h / R) off the treads' normal for a step of height h (37° for 10 mm on a 5 cm dome).
Followed, that turns the tool by as much while the pad climbs the edge, and back once it is on
the tread: a tilt of tens of degrees against surfaces on either side that are both flat.

What tells the edge from a curve is how fast the misalignment grows. Sliding at v over a
surface whose curvature stays below ``alignment.curvature_max`` (κ), the normal turns at most
at κ v, and the misalignment grows at most as fast (less, as the tool turns after it); hitting
an edge, it jumps (a step up is an impact). Growing faster than ``edge_factor`` κ v, and than
``MIN_JUMP_RATE`` whatever the speed (a tool slowing down while it still turns after a curve
is no edge), it makes the alignment's torque term hold (the feed-forward, and its learning,
too) until the misalignment has fallen to half its peak (the pad is over the edge) or the tool
has slid ``edge_hold_distance`` (a curve after all). The force keeps its own control: to it,
the step is an impact.

A step down is not caught: the pad rolls over its edge as over a pipe of radius 0, the
misalignment growing at about v / R, which a pipe of the pad's own radius shows as well.

Plain floats: this runs every control tick.
"""

from __future__ import annotations

from typing import NamedTuple

# [rad/s] the misalignment's growth rate below which no edge is seen at any speed: a 2 mm step
# on the 5 cm dome jumps 16°, through the torque filter at over 1 rad/s.
MIN_JUMP_RATE = 0.5


class EdgeHold(NamedTuple):
    """Attributes:
    left: distance the tool may still slide while the hold lasts [m] (0: no hold).
    peak: the largest misalignment the torque reported during the hold [rad].
    """

    left: float = 0.0
    peak: float = 0.0


NO_HOLD = EdgeHold()


def edge_hold_update(
    hold: EdgeHold,
    misalignment: float,
    growth: float,
    speed: float,
    sliding: bool,
    edge_rate: float,
    hold_distance: float,
    dt: float,
) -> EdgeHold:
    """The hold after one tick.

    Args:
        hold: the hold before it.
        misalignment: what the filtered torque reports, |τ| / (F R) [rad].
        growth: how fast it grew this tick [rad/s].
        speed: the tool's filtered tangential speed [m/s].
        sliding: pressing, and sliding at least at the feed-forward's minimum speed.
        edge_rate: the growth rate per unit of speed above which it is an edge, edge_factor κ
            [rad/m].
        hold_distance: the most a hold lasts, in sliding [m].
        dt: the control period [s].
    """
    if hold.left > 0.0:
        left = hold.left - speed * dt
        peak = max(hold.peak, misalignment)
        if left <= 0.0 or misalignment < 0.5 * peak or not sliding:
            return NO_HOLD
        return EdgeHold(left, peak)
    if sliding and growth > max(edge_rate * speed, MIN_JUMP_RATE):
        return EdgeHold(hold_distance, misalignment)
    return hold


__all__ = ["MIN_JUMP_RATE", "NO_HOLD", "EdgeHold", "edge_hold_update"]
