"""End to end in Debian's chromium: the dexterity gauges, the round trip, the coverage map (with
its reset) and the trace plot, on ``omnisurf demo``; the controller's state is checked through an
independent Zenoh subscriber."""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

from tests.console.browser_actions import (
    ACTION_TIMEOUT_MS,
    console_url,
    hold_button,
    hold_until,
    press,
)
from tests.console.test_console_browser import (
    ARTIFACTS,
    StateWatch,
    _start_demo,
    _stop_demo,
    pytestmark,  # noqa: F401  (skips without chromium)
)
from transport.wire.session import free_tcp_endpoint


def _status_text(page) -> str:  # noqa: ANN001
    """The text of the panel's status markdown (the one holding the lease line)."""
    lease = page.get_by_text("Lease holder:", exact=False).first
    return lease.locator("xpath=ancestor::*[contains(., 'Coverage:')][1]").inner_text()


def test_console_shows_dexterity_round_trip_coverage_and_trace(
    open_page: Callable[..., Any],
) -> None:
    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    demo, endpoint = _start_demo(port)
    watch: StateWatch | None = None
    # Waits on the page are generous: chromium renders the 3D scene in software, and on a
    # loaded machine the page may take many seconds to answer.
    page_wait = ACTION_TIMEOUT_MS
    try:
        watch = StateWatch(endpoint)
        w = watch
        w.wait("the first state", lambda: w.state is not None, timeout=60.0)
        page = open_page(viewport={"width": 1200, "height": 1400})
        page.goto(console_url(port))
        page.get_by_role("button", name="E-STOP").wait_for(timeout=page_wait)
        page.get_by_text("connected", exact=False).first.wait_for(timeout=page_wait)
        assert page.get_by_text("Trace on the surface", exact=False).count() >= 1

        # Round trip: the probe runs while connected, whether or not this console holds
        # the lease.
        page.get_by_text(re.compile(r"Round trip:\s*[0-9.]+ ms")).wait_for(timeout=page_wait)

        press(page, "Take control")
        w.wait("the lease", lambda: bool(w.status and w.status.lease_holder), timeout=30.0)
        hold_button(
            page, "Approach (hold)", "teleop (in contact)", lambda: w.state.mode == "teleop"
        )

        # Gauges show the controller's numbers.
        m = w.state.manipulability
        page.get_by_text(re.compile(r"Manipulability:\s*0\.\d{4}")).wait_for(timeout=page_wait)
        page.get_by_text(re.compile(r"Reach margin:\s*0\.\d{3} m")).wait_for(timeout=page_wait)
        page.get_by_text(re.compile(r"Joint-limit margin:\s*\d\.\d\d rad")).wait_for(
            timeout=page_wait
        )
        assert 0.004 < m < 0.2
        assert page.get_by_role("progressbar").count() >= 3

        # Slide the tool along the pipe with Enable held: work accumulates.
        assert "nothing worked yet" in _status_text(page)
        tool_x = page.get_by_role("slider").nth(0)
        # On a loaded machine a press can land while the page is still laying out, so an
        # unanswered hold is released and pressed again. A release puts the sliders back to
        # zero: each attempt sets the tool's slider first.
        for attempt in range(6):
            tool_x.focus()
            for _ in range(10):  # 0.05 m/s: a margin over the 0.02 m/s looked for
                page.keyboard.press("ArrowRight")
            # The slider's value reaches the console at viser's GUI update rate: wait for it.
            page.wait_for_function(
                "el => parseFloat(el.getAttribute('aria-valuenow')) > 0",
                arg=tool_x.element_handle(),
                timeout=page_wait,
            )
            if not hold_until(
                page,
                "Enable (hold)",
                lambda: abs(w.state.tool_twist.linear.x) > 0.02,
                timeout=20.0,
            ):
                continue
            print(f"the tool slid at hold {attempt + 1}")
            # Hold again while the coverage text catches up (work accumulates only in motion).
            tool_x.focus()
            for _ in range(10):
                page.keyboard.press("ArrowRight")
            hold_button(
                page,
                "Enable (hold)",
                "the coverage's uniformity",
                lambda: page.get_by_text(re.compile(r"uniformity CV \d+ %")).count() > 0,
            )
            break
        else:
            raise AssertionError(f"the tool never slid; modes seen: {w.modes}")
        status = _status_text(page)
        worked = re.search(r"over (\d+) cm² \(([0-9.]+) J\)", status)
        assert worked is not None, status
        assert int(worked.group(1)) > 0 and float(worked.group(2)) > 0.0
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "console_features.png"), full_page=True)

        press(page, "Reset coverage")
        page.get_by_text("nothing worked yet", exact=False).first.wait_for(timeout=page_wait)

        press(page, "E-STOP")
        w.wait("mode stopped", lambda: w.state.mode == "stopped", timeout=30.0)
    finally:
        if watch is not None:
            watch.close()
        code = _stop_demo(demo)
    assert code == 0, f"omnisurf demo exited with {code}"
