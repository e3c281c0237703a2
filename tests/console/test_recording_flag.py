"""A recording that failed (a full disk) shows as a line of its own in the console's status,
named by the controller's status, while the session goes on."""

from __future__ import annotations

from console.controls import Controls
from console.security import secure_viser_server
from tests.console.test_command_seat_browser import FakeLink
from transport.wire.session import free_tcp_endpoint


def test_a_failed_recording_is_a_status_line_of_its_own() -> None:
    server = secure_viser_server("127.0.0.1", int(free_tcp_endpoint().rsplit(":", 1)[1]))
    try:
        link = FakeLink()
        controls = Controls(server, link)  # type: ignore[arg-type]
        controls.refresh()
        assert "Recording FAILED" not in controls.status.content
        link.status.recording_error = "/data/rec/s.mcap: [Errno 28] No space left on device"
        controls.refresh()
        assert (
            "**Recording FAILED:** /data/rec/s.mcap: [Errno 28] No space left on device; "
            "not recording" in controls.status.content
        )
    finally:
        server.stop()
