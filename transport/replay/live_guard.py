"""A replay never starts beside a live robot of the same name.

Replays publish under their own root (``omnisurf_replay/<robot>/``), so a console or a
controller on the live keys never takes a recording for the robot. Starting one under the name
of a robot whose controller is alive on the same network is still refused: the operator at a
console of the real robot and the one watching the replay would see the same name, and one
slip of a flag (``omnisurf console --replay``) apart is too close. A controller announces
itself with the liveliness token ``omnisurf/<robot>/alive`` (``ControllerService``).
"""

from __future__ import annotations

import threading
from typing import Any

from transport.replay.routes import ReplayError
from transport.wire import keys

DEFAULT_WAIT = 1.0  # [s] for the peers' tokens to arrive after the session opened


def live_controller(session: Any, robot: str, wait_s: float = DEFAULT_WAIT) -> bool:
    """Whether a live controller of ``robot`` announces itself to ``session`` within ``wait_s``.

    A liveliness subscriber with history sees the tokens present when it is declared and those
    that arrive while the session's links come up.
    """
    seen = threading.Event()
    sub = session.liveliness().declare_subscriber(
        keys.alive(robot), lambda sample: seen.set(), history=True
    )
    try:
        return seen.wait(wait_s)
    finally:
        sub.undeclare()


def refuse_beside_live_robot(session: Any, robot: str, wait_s: float = DEFAULT_WAIT) -> None:
    """Raises ``ReplayError`` when a live controller of ``robot`` is reachable."""
    if live_controller(session, robot, wait_s):
        raise ReplayError(
            f"robot {robot!r} has a live controller on this network (its token "
            f"{keys.alive(robot)}): a replay refuses to start under a live robot's name; give "
            "--robot another name (the console joins it with --replay --robot NAME)"
        )
