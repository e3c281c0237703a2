"""A recording that hits a file-size limit (a full disk as the service sees it): a fault event
within 1 s, the service keeps its loop rate, and the controller keeps running; a record
directory without the stated free space is refused at start."""

from __future__ import annotations

import os
import resource
import signal
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import zenoh

from tests.priority import prioritised_and
from tests.transport.service.service_rig import wait_for
from transport.wire import codec, keys
from transport.wire import msgtypes as t
from transport.wire.session import free_tcp_endpoint, open_session

REPO = Path(__file__).resolve().parents[3]
ROBOT = "diskfull"
LIMIT = 2 << 20  # [bytes]: the file-size limit the controller runs under


def _limited() -> None:
    resource.setrlimit(resource.RLIMIT_FSIZE, (LIMIT, LIMIT))


def test_a_full_disk_is_a_fault_event_within_1_s_and_the_loop_keeps_its_rate(
    tmp_path: Path,
) -> None:
    endpoint = free_tcp_endpoint()
    record_dir = tmp_path / "rec"
    controller = subprocess.Popen(
        [sys.executable, "-m", "omnisurf_cli.main", "controller", "--target", "sim",
         "--robot", ROBOT, "--listen", endpoint, "--record-dir", str(record_dir)],
        cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        env={**os.environ, "OMNISURF_RUNTIME_DIR": str(tmp_path / "rt")},
        preexec_fn=prioritised_and(_limited), start_new_session=True,  # 500 Hz: real time
    )  # fmt: skip
    session: zenoh.Session | None = None
    events: list[tuple[float, str, str]] = []
    statuses: list[tuple[float, Any]] = []
    lock = threading.Lock()

    def on_event(sample: Any) -> None:
        msg, _ = codec.decode_sample(sample, t.CONTROLLER_EVENT)
        if msg is not None:
            with lock:
                events.append((time.monotonic(), msg.level, msg.text))

    def on_status(sample: Any) -> None:
        msg, _ = codec.decode_sample(sample, t.CONTROLLER_STATUS)
        if msg is not None:
            with lock:
                statuses.append((time.monotonic(), msg))

    try:
        session = open_session(connect=[endpoint])
        session.declare_subscriber(keys.events(ROBOT), on_event)
        session.declare_subscriber(keys.status(ROBOT), on_status)
        assert wait_for(lambda: any(list(record_dir.glob("*.mcap"))), 60.0), "no recording"
        path = next(record_dir.glob("*.mcap"))
        # The moment the file stops growing at the limit, then the fault event.
        assert wait_for(lambda: path.stat().st_size >= LIMIT - 64 * 1024, 120.0), "never full"
        full_at = time.monotonic()
        assert wait_for(
            lambda: any(
                level == "fault" and "recording stopped" in text for _, level, text in events
            ),
            10.0,
        ), events
        fault_at = next(w for w, level, text in events if "recording stopped" in text)
        print(f"fault event {fault_at - full_at:+.3f} s after the file reached its limit")
        assert fault_at - full_at <= 1.0
        # The loop runs on at the rate it had while recording (the same machine, the same
        # load), and the status says the recording drops.
        assert wait_for(lambda: len([s for w, s in statuses if w > fault_at + 1.0]) >= 9, 30.0)
        before = [s.loop_rate_hz for w, s in statuses if w < full_at][1:]  # [0]: the start
        after = [s for w, s in statuses if w > fault_at + 1.0]
        rates = [s.loop_rate_hz for s in after]
        print(f"loop rate before {statistics.median(before):.0f} Hz, after "
              f"{statistics.median(rates):.0f} Hz (median)")  # fmt: skip
        assert len(before) >= 3, before
        # A loop the failure stalled or slowed would show here; the machine's own load moves
        # both medians (212-443 Hz beside two busy processes and another test), so the bound
        # is loose.
        assert statistics.median(rates) >= 0.6 * statistics.median(before), (before, rates)
        assert after[-1].recording_dropped > after[0].recording_dropped
        # The status carries the failure too (the console shows it as a line of its own).
        assert str(path) in after[-1].recording_error, after[-1].recording_error
        early = [s for w, s in statuses if fault_at < w <= fault_at + 1.0]
        assert early and early[-1].recording_error, "the status named no error within 1 s"
        assert controller.poll() is None, "the controller stopped"
    finally:
        if session is not None:
            session.close()
        if controller.poll() is None:
            os.killpg(controller.pid, signal.SIGINT)
            try:
                controller.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(controller.pid, signal.SIGKILL)
                controller.wait()
        if controller.stderr is not None:
            controller.stderr.close()


def test_a_record_dir_without_free_space_is_refused(tmp_path: Path) -> None:
    import shutil

    from omnisurf_cli import service_lifecycle

    free = shutil.disk_usage(tmp_path).free
    code = (
        "import sys; from omnisurf_cli import service_lifecycle as s; "
        f"s.MIN_FREE_BYTES = {free + (1 << 40)}; "
        "from omnisurf_cli.main import app; sys.argv[0] = 'omnisurf'; app()"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, "controller", "--target", "sim", "--robot", ROBOT,
         "--listen", free_tcp_endpoint(), "--record-dir", str(tmp_path / "rec")],
        cwd=REPO, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2, done.stderr[-2000:]
    assert "recording needs at least" in done.stderr and "--no-record" in done.stderr
    assert service_lifecycle.MIN_FREE_BYTES == 256 << 20
