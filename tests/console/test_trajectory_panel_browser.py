"""The Trajectory panel in Debian's chromium (Playwright): the operator opens the folder, picks
a spiral and types a pitch; the console's panel holds them and shows the spiral's inputs."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from typing import Any

import pytest

from bench.browser import CHROMIUM
from console.app import ConsoleApp
from tests.console.browser_actions import ACTION_TIMEOUT_MS, console_url
from tests.waits import wait_until
from transport.wire.session import free_tcp_endpoint

pytestmark = pytest.mark.skipif(not os.path.exists(CHROMIUM), reason=f"{CHROMIUM} missing")


def _wait(what: str, pred: Callable[[], bool], timeout: float = 30.0) -> None:
    wait_until(what, pred, timeout, poll=0.02)


@pytest.fixture
def app() -> Iterator[ConsoleApp]:
    """A console whose link is never opened (no controller needed to choose a path)."""
    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    console = ConsoleApp([free_tcp_endpoint()], "sim", port=port, gamepad=None)
    try:
        yield console
    finally:
        console.server.stop()


def test_operator_picks_a_spiral_and_its_pitch_in_the_browser(
    app: ConsoleApp, open_page: Callable[..., Any]
) -> None:
    panel = app.trajectory
    page = open_page(viewport={"width": 1200, "height": 1000})
    page.goto(console_url(app.server.get_port()))
    page.get_by_text("Trajectory", exact=True).click(timeout=ACTION_TIMEOUT_MS)
    width = page.get_by_label("Width [m]", exact=True)
    width.wait_for(timeout=ACTION_TIMEOUT_MS)  # the raster's inputs first
    pattern = page.get_by_role("combobox", name="Pattern")
    pattern.click()
    page.get_by_role("option", name="spiral").click()
    _wait("spiral chosen", lambda: panel.kind.value == "spiral")
    pitch = page.get_by_label("Pitch [m]", exact=True)
    pitch.wait_for(timeout=ACTION_TIMEOUT_MS)
    width.wait_for(state="hidden", timeout=ACTION_TIMEOUT_MS)
    pitch.fill("0.04")
    pitch.press("Enter")
    _wait("the pitch", lambda: panel.inputs["pitch"].value == pytest.approx(0.04))
    choice = panel.choice()
    assert choice.kind == "spiral" and choice.fields["pitch"] == pytest.approx(0.04)
    shown = f"{choice.length():.2f} m, {choice.duration():.1f} s"
    page.get_by_text(shown, exact=False).wait_for(timeout=ACTION_TIMEOUT_MS)
