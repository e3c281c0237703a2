"""Waiting in a test: on a condition, with a deadline generous enough for a loaded machine,
never a fixed sleep."""

from __future__ import annotations

import time
from collections.abc import Callable

import pytest


def wait_until(
    what: str, condition: Callable[[], bool], timeout: float, poll: float = 0.05
) -> None:
    """Polls ``condition`` every ``poll`` [s] until it holds; fails the test naming ``what``
    after ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(poll)
    pytest.fail(f"timed out after {timeout} s waiting for {what}")
