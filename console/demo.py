"""``omnisurf demo``: a simulated controller in a child process and a console joined to it.

The controller (``omnisurf controller --target sim``) listens on a free loopback port; the
console connects to it. SIGINT or SIGTERM stops the console, then sends SIGINT to the child
(which retracts and exits) and waits for it. The child dies with the demo whatever kills the
demo (``PR_SET_PDEATHSIG``): a SIGKILLed demo leaves no simulated controller running behind it.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import threading
import webbrowser

from console.app import ConsoleApp
from transport.wire.session import free_tcp_endpoint

CHILD_STOP_TIMEOUT = 10.0  # [s] for the controller to retract and exit before it is killed
PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with(parent: int) -> None:
    """Run in a child between fork and exec: the kernel sends the child SIGKILL when the thread
    that forked it ends (here the demo's main thread, which lives as long as the demo); a parent
    already gone before the call is caught by its pid."""
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0 or os.getppid() != parent:
        os._exit(1)


def controller_command(endpoint: str, robot: str = "sim") -> list[str]:
    """The command line of the simulated controller listening on ``endpoint``."""
    return [
        sys.executable,
        "-m",
        "omnisurf_cli.main",
        "controller",
        "--target",
        "sim",
        "--robot",
        robot,
        "--listen",
        endpoint,
    ]


def stop_child(child: subprocess.Popen[bytes], timeout: float = CHILD_STOP_TIMEOUT) -> int:
    """SIGINT to the child, wait ``timeout`` [s], then kill it; returns its exit code."""
    if child.poll() is None:
        child.send_signal(signal.SIGINT)
        try:
            return child.wait(timeout)
        except subprocess.TimeoutExpired:
            child.kill()
    return child.wait()


def run_demo(port: int = 8080, host: str = "127.0.0.1", open_browser: bool = True) -> int:
    """Runs the demo until SIGINT or SIGTERM; returns the exit code (0 on a clean stop).

    Args:
        port: the console's web port.
        host: the console's web address.
        open_browser: open the console in the default browser.
    """

    endpoint = free_tcp_endpoint()
    demo_pid = os.getpid()
    child = subprocess.Popen(controller_command(endpoint), preexec_fn=lambda: die_with(demo_pid))
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    try:
        app = ConsoleApp([endpoint], "sim", host, port)
        print(
            f"omnisurf demo: console at {app.url} (controller on {endpoint}); Ctrl-C stops",
            flush=True,
        )
        if open_browser:
            webbrowser.open(app.url)

        def watch_child() -> None:
            child.wait()
            stop.set()

        watcher = threading.Thread(target=watch_child, name="demo-child", daemon=True)
        watcher.start()
        app.run(stop)
    finally:
        code = stop_child(child)
    if code not in (0, -signal.SIGINT):
        print(f"omnisurf demo: the controller exited with {code}", file=sys.stderr)
        return 1
    return 0
