"""One browser for every browser test of the console: Debian's chromium, launched once per test
session by Playwright (a launch costs seconds and a few hundred MB on these machines), and a
fresh context (cookies, storage) per page, closed after each test."""

from __future__ import annotations

import os
import subprocess
import threading
import tomllib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import pytest

from bench.browser import CHROMIUM, CHROMIUM_ARGS
from console.app import ConsoleApp
from console.demo import controller_command, stop_child
from tests.console.browser_actions import ACTION_TIMEOUT_MS
from tests.waits import wait_until
from transport.wire.session import free_tcp_endpoint


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    """The session's chromium; skips the test when chromium or Playwright is missing."""
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} missing (apt-get install -y chromium)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright not installed")
    pw = sync_api.sync_playwright().start()
    try:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()
    finally:
        pw.stop()


@pytest.fixture
def open_page(browser: Any) -> Iterator[Callable[..., Any]]:
    """``open_page(**context_options)``: a page in a context of its own (``viewport``,
    ``ignore_https_errors`` ...); every context it made is closed after the test."""
    contexts: list[Any] = []

    def open_(**options: Any) -> Any:
        context = browser.new_context(**options)
        context.set_default_timeout(ACTION_TIMEOUT_MS)
        contexts.append(context)
        return context.new_page()

    yield open_
    for context in contexts:
        context.close()


@dataclass
class Rig:
    app: ConsoleApp
    child: subprocess.Popen[bytes]

    def params(self) -> dict:
        """The parameters of a fresh description reply."""
        description = self.app.link.fetch_description()
        assert description is not None
        return tomllib.loads(description.params_toml)


@pytest.fixture(scope="module")
def rig() -> Iterator[Rig]:
    endpoint = free_tcp_endpoint()
    child = subprocess.Popen(controller_command(endpoint))
    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    app = ConsoleApp([endpoint], "sim", port=port)
    stop = threading.Event()
    runner = threading.Thread(target=app.run, args=(stop,), name="console-app", daemon=True)
    runner.start()
    try:
        wait_until("the description in the panel", lambda: app.tuning.params is not None, 60.0)
        wait_until("the lease", lambda: app.link.lease("acquire").ok, 10.0)
        yield Rig(app, child)
    finally:
        stop.set()
        runner.join(10.0)
        code = stop_child(child)
        assert code in (0, -2), f"the controller exited with {code}"
