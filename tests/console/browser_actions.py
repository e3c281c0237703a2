"""What an operator does with a mouse, for the browser tests: hold a button until something
holds (the console's hold-to-run controls), on a deadline generous enough for a loaded machine."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import pytest

# What a page's actions without a timeout of their own (a click, a scroll) wait: chromium draws
# the 3-D scene in software, and on a loaded machine a page may take tens of seconds to settle
# after a click (Playwright's own default is 30 s).
ACTION_TIMEOUT_MS = 120_000

# The 3-D view's pixel ratio under test: chromium draws the scene in software (SwiftShader), and
# at the full ratio one frame of a 1200 x 1400 page takes most of a core on a loaded machine, so a
# click or a query waits behind the drawing. A quarter of the pixels keeps every control and
# text as an operator sees it (the panel is not part of the 3-D canvas).
TEST_PIXEL_RATIO = 0.5


def console_url(port: int, scheme: str = "http", **query: str) -> str:
    """The console's page on this machine, its 3-D view drawn at ``TEST_PIXEL_RATIO`` (viser's
    ``fixedDpr`` parameter, which also turns its adaptive ratio off)."""
    params = "&".join(f"{k}={v}" for k, v in {**query, "fixedDpr": TEST_PIXEL_RATIO}.items())
    return f"{scheme}://127.0.0.1:{port}/?{params}"


def press(page: Any, name: str, exact: bool = False, force: bool = True) -> None:
    """Clicks the button ``name``. The click returns once it is delivered: the console's buttons
    never navigate, and Playwright's wait for "scheduled navigations" after a click is a round
    trip to the page's main thread, which a software-drawn frame can hold past any timeout (what
    a test looks for after a click it waits for on its own deadline). ``force`` skips the wait for
    the button to be visible and still (a 3-D page may not settle); a dialog's buttons want it."""
    page.get_by_role("button", name=name, exact=exact).click(force=force, no_wait_after=True)


def hold_until(
    page: Any, name: str, until: Callable[[], bool], timeout: float = ACTION_TIMEOUT_MS / 1e3
) -> bool:
    """Presses the button ``name`` with the mouse and keeps it down until ``until()`` holds or
    ``timeout`` [s] passed; whether it held. The button is released in any case."""
    button = page.get_by_role("button", name=name)
    # Finding and scrolling to the button wait as long as any action of the page (a loaded
    # machine's software-rendered page may take that); ``timeout`` bounds the hold alone.
    button.wait_for(timeout=ACTION_TIMEOUT_MS)
    button.scroll_into_view_if_needed(timeout=ACTION_TIMEOUT_MS)
    box = button.bounding_box()
    assert box is not None, f"button {name!r} has no box"
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    try:
        deadline = time.monotonic() + timeout
        while not until():
            if time.monotonic() > deadline:
                return False
            time.sleep(0.05)
        return True
    finally:
        page.mouse.up()


def hold_button(
    page: Any,
    name: str,
    what: str,
    until: Callable[[], bool],
    timeout: float = ACTION_TIMEOUT_MS / 1e3,
) -> None:
    """``hold_until``, failing the test naming ``what`` when ``until()`` never held."""
    if not hold_until(page, name, until, timeout):
        pytest.fail(f"timed out holding {name!r} for {what}")
