"""Real-time processes under test at the priority their deployment gives them.

The relay's 60 ms stop, the controller's 500 Hz loop and the gateway's 500 Hz stream are
real-time properties: on the robot's computer they hold because those processes are scheduled
ahead of the rest. Beside two busy processes and the other test worker, a process at the default
priority gets its fair share of a core and no more, and went 80 ms without being scheduled
(the relay's stop gap) or ran its loop at 320 Hz. At nice ``NICE`` (and its session's
scheduling group too) they keep their bounds. Raising a priority takes CAP_SYS_NICE; without
it they run at the default, as a user's own unprivileged run does.

The console's browser stands for the operator's own computer: beside two busy processes a
software-rendered page went over 120 s without answering a click, so it runs raised too, and so
does the demo it drives (console server, controller and world)."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Callable
from pathlib import Path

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


def prioritised_executable(program: str, directory: Path) -> str:
    """A wrapper of ``program`` in ``directory`` that raises its own priority (as
    ``prioritised``), then execs ``program`` with its arguments; its path.

    For a program another library starts (Playwright's chromium), where no ``preexec_fn`` can
    be given. Where the priority cannot be raised, ``program`` runs at the default."""
    wrapper = directory / f"prioritised-{Path(program).name}"
    wrapper.write_text(
        f"#!{sys.executable}\n"
        "import contextlib, os, sys\n"
        "with contextlib.suppress(OSError):\n"
        f"    os.setpriority(os.PRIO_PROCESS, 0, {NICE})\n"
        "with contextlib.suppress(OSError):\n"
        "    with open('/proc/self/autogroup', 'w') as f:\n"
        f"        f.write('{NICE}')\n"
        f"os.execv({program!r}, [{program!r}, *sys.argv[1:]])\n"
    )
    wrapper.chmod(0o755)
    return str(wrapper)
