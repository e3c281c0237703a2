"""Real-time processes under test at the priority their deployment gives them.

The relay's 60 ms stop, the controller's 500 Hz loop, the gateway's 500 Hz stream and a
replay's pacing are real-time properties: on the robot's computer they hold because those
processes are scheduled ahead of the rest. Beside two busy processes and the other test
worker, a process at the default priority gets its fair share of a core and no more: the
relay's bridge stand-in went 50 ms unscheduled, a controller's loop ran at 320 Hz, a replay
fell 5 % behind its clock. At nice ``NICE`` (and its session's scheduling group too) they keep
their bounds. Raising a priority takes CAP_SYS_NICE; without it they run at the default, as a
user's own unprivileged run does."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable

NICE = -10


def prioritised() -> None:
    """In the child between fork and exec, after its ``setsid``: nice ``NICE`` for it and for
    its session's scheduling group (``/proc/self/autogroup``), where this user may set them."""
    with contextlib.suppress(OSError):
        os.setpriority(os.PRIO_PROCESS, 0, NICE)  # its threads and children inherit it
    with contextlib.suppress(OSError):
        fd = os.open("/proc/self/autogroup", os.O_WRONLY)
        try:
            os.write(fd, str(NICE).encode())
        finally:
            os.close(fd)


def prioritised_and(then: Callable[[], None]) -> Callable[[], None]:
    """A ``preexec_fn``: ``prioritised()``, then ``then()`` (e.g. a resource limit)."""

    def preexec() -> None:
        prioritised()
        then()

    return preexec
