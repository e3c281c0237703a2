"""Waiting in a test: on a condition, with a deadline generous enough for a loaded machine,
never a fixed sleep."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

import pytest

T = TypeVar("T")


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
    if not condition():  # one last look: the sleep may have spanned the deadline
        pytest.fail(f"timed out after {timeout} s waiting for {what}")


def value_within(what: str, get: Callable[[], T], timeout: float, poll: float = 0.005) -> T:
    """``get()`` once it is truthy, polled every ``poll`` [s]; fails the test naming ``what``
    after ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while True:
        value = get()
        if value:
            return value
        if time.monotonic() >= deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {what}")
        time.sleep(poll)


def holds_within(condition: Callable[[], bool], timeout: float, poll: float = 0.01) -> bool:
    """Polls ``condition`` every ``poll`` [s] for up to ``timeout`` [s]; whether it held (for a
    test that also looks at the failure, or leaves the failing to its caller)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(poll)
    return condition()
