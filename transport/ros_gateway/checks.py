"""What must hold before ``RosRobot`` commands and while it does, besides fresh feedback: the
bridge's routes and the relay (the link), and the UR's latched status (the modes and the
External Control program). Each check returns (fault kind, reason) or None."""

from __future__ import annotations

from transport.ros_gateway.config import ROBOT_RUNNING, SAFETY_NORMAL, RosRobotConfig
from transport.ros_gateway.liveliness import RelayWatch, RouteCheck
from transport.wire.validate import BRIDGE_ROUTE, RELAY, ROBOT_MODE, ROBOT_PROGRAM, SAFETY_MODE

Problem = tuple[str, str] | None


def link_problem(check: RouteCheck, relay: RelayWatch | None) -> Problem:
    """A route of another type (refuse), a route missing, or the relay absent (when used)."""
    if check.wrong:
        return BRIDGE_ROUTE, "refusing to command: " + "; ".join(check.wrong)
    if check.missing:
        return BRIDGE_ROUTE, "no route: " + "; ".join(check.missing)
    if relay is not None and not relay.present:
        return RELAY, (
            f"no safety relay: no liveliness token on {relay.key} (start `omnisurf relay`, or "
            "--no-relay on a bench)"
        )
    return None


def mode_problem(
    cfg: RosRobotConfig,
    keys: dict[str, str],
    safety: tuple[int, str] | None,
    mode: tuple[int, str] | None,
    program: bool | None,
) -> Problem:
    """The safety mode not NORMAL, the robot mode not RUNNING, the program not running (or,
    when required, none received); ``keys``: the robot's bridge keys by topic field."""
    if safety is None and cfg.require_safety_mode:
        return SAFETY_MODE, f"no safety mode received on {keys['safety_mode']}"
    if safety is not None and safety[0] != SAFETY_NORMAL:
        return SAFETY_MODE, f"safety mode {safety[1]} ({safety[0]}): allowed NORMAL"
    if mode is None and cfg.require_robot_mode:
        return ROBOT_MODE, f"no robot mode received on {keys['robot_mode']}"
    if mode is not None and mode[0] != ROBOT_RUNNING:
        return ROBOT_MODE, f"robot mode {mode[1]} ({mode[0]}): allowed RUNNING"
    key = keys["program_running"]
    if program is None and cfg.require_program_running:
        return ROBOT_PROGRAM, f"no robot_program_running received on {key}"
    if program is False:
        return ROBOT_PROGRAM, (
            f"the External Control program is not running ({key} false): start it on the pendant"
        )
    return None
