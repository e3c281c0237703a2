"""The console under load, as a browser sees it: ``omnisurf demo`` (a simulated controller on the
pipe plus the console) in a child process, Debian's chromium on its page through Playwright, and
a driver on Zenoh that holds the lease, brings the tool into contact and runs the automatic
raster (streaming deadman-held operator commands), so the scene, the plots, the trace and the
coverage map all move.

Measured over ``seconds``:

- scene update rate: websocket frames received by the page that carry a scene-node update
  (the robot's links, the contact frame, the trace), per second;
- plot update rate: per uPlot, frames that carry new data for it, per second (the slowest and
  the fastest plot are reported);
- the console process's CPU share (user + system time over wall time, in cores; the controller is
  its child process and is not counted), and the controller's, from /proc.

Frames are decoded as viser 1.1 sends them: a 16-byte header (decompressed and compressed sizes),
a zstd-compressed msgpack ``{"messages": [...]}``, then raw buffers. Prints one JSON object.
Targets: scene >= 30 Hz, plots >= 10 Hz, console < 0.5 core.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

import msgspec
import zstandard

from bench.browser import CHROMIUM, CHROMIUM_ARGS
from console.link import ControllerLink
from transport.wire.session import free_tcp_endpoint

ROOT = Path(__file__).resolve().parents[1]
TARGETS = {"scene_hz": 30.0, "plot_hz": 10.0, "console_cpu_cores": 0.5}
OPERATOR_HZ = 20.0


class FrameCounter:
    """Counts, per websocket frame, which kinds of update it carries."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.counting = False
        self.frames = 0
        self.bytes = 0
        self.scene_frames = 0
        self.plot_frames: Counter[str] = Counter()  # uPlot uuid -> frames with data for it
        self.message_types: Counter[str] = Counter()
        self.plot_uuids: set[str] = set()
        self._zstd = zstandard.ZstdDecompressor()

    def on_frame(self, payload: Any) -> None:
        if not isinstance(payload, bytes | bytearray) or len(payload) < 16:
            return
        size = int.from_bytes(payload[0:8], "little")
        clen = int.from_bytes(payload[8:16], "little")
        try:
            inner = self._zstd.decompress(bytes(payload[16 : 16 + clen]), max_output_size=size)
            messages = msgspec.msgpack.decode(inner)["messages"]
        except Exception:  # not a viser frame: not counted
            return
        scene = False
        plots: set[str] = set()
        for m in messages:
            kind = str(m.get("type", "?"))
            if kind == "GuiUplotMessage":
                self.plot_uuids.add(m["uuid"])
            if kind.startswith("SceneNode") or kind.startswith("Set") or "Scene" in kind:
                scene = True
            updates = m.get("updates") or {}
            if (
                kind == "GuiUpdateMessage"
                and m.get("uuid") in self.plot_uuids
                and "data" in updates
            ):
                plots.add(m["uuid"])
            with self.lock:
                if self.counting:
                    self.message_types[kind] += 1
        with self.lock:
            if not self.counting:
                return
            self.frames += 1
            self.bytes += len(payload)
            self.scene_frames += int(scene)
            for uuid in plots:
                self.plot_frames[uuid] += 1

    def start(self) -> None:
        with self.lock:
            self.counting = True


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process [s], from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _children(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(p) for p in path.read_text().split()] if path.exists() else []


class Driver:
    """Holds the lease, approaches, starts the raster and streams deadman-held commands."""

    def __init__(self, endpoint: str) -> None:

        self.states = 0  # ControllerStates received
        self.link = ControllerLink(
            "sim", [endpoint], console_id="bench-driver", on_state=lambda _: self._count()
        )
        self.modes: list[str] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._stream, daemon=True)

    def start(self, timeout: float = 30.0) -> str:
        link = self.link
        link.open()
        deadline = time.monotonic() + timeout
        while link.state is None and time.monotonic() < deadline:
            time.sleep(0.05)
        link.lease("acquire")
        link.mode("approach")
        while time.monotonic() < deadline and getattr(link.state, "mode", "") != "teleop":
            time.sleep(0.05)
        seen = link.event_count
        link.send_raster(width=0.3, step_over=0.03, passes=8, speed=0.05)
        link.wait_event("trajectory set", seen, timeout=2.0)  # the put may lag the query
        link.mode("auto")
        self._thread.start()
        return str(getattr(link.state, "mode", "?"))

    def _count(self) -> None:
        self.states += 1

    def _stream(self) -> None:
        while not self._stop.wait(1.0 / OPERATOR_HZ):
            self.link.send_operator((0.0, 0.0), (0.0, 0.0, 0.0), enable=True)
            mode = str(getattr(self.link.state, "mode", "?"))
            if not self.modes or self.modes[-1] != mode:
                self.modes.append(mode)

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(1.0)
        self.link.send_operator((0.0, 0.0), (0.0, 0.0, 0.0), enable=False)
        self.link.close()


def _start_demo(port: int) -> tuple[subprocess.Popen[str], str]:
    demo = subprocess.Popen(
        [sys.executable, "-m", "omnisurf_cli.main", "demo", "--no-browser", "--port", str(port)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    assert demo.stdout is not None
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        line = demo.stdout.readline()
        if not line:
            break
        found = re.search(r"controller on (tcp/[0-9.]+:\d+)", line)
        if found:
            threading.Thread(target=demo.stdout.read, daemon=True).start()  # keep draining
            return demo, found.group(1)
    demo.kill()
    raise RuntimeError("omnisurf demo did not print its endpoint")


def run(seconds: float = 20.0, warmup: float = 5.0) -> dict[str, Any]:
    """Runs the measurement; returns the figures (see the module)."""
    from playwright.sync_api import sync_playwright

    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    demo, endpoint = _start_demo(port)
    driver = Driver(endpoint)
    counter = FrameCounter()
    result: dict[str, Any] = {"benchmark": "console", "seconds": seconds}
    try:
        result["driver_mode"] = driver.start()
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.on("websocket", lambda ws: ws.on("framereceived", counter.on_frame))
            page.goto(f"http://127.0.0.1:{port}/")
            page.get_by_role("button", name="E-STOP").wait_for(timeout=30_000)
            page.get_by_text("Trace on the surface", exact=False).first.wait_for(timeout=30_000)
            page.wait_for_timeout(warmup * 1000.0)  # frames are delivered while Playwright waits
            controller = _children(demo.pid)
            cpu0 = _cpu_seconds(demo.pid)
            ctl0 = sum(_cpu_seconds(p) for p in controller)
            t0 = time.monotonic()
            counter.start()
            states0 = driver.states
            page.wait_for_timeout(seconds * 1000.0)  # Playwright delivers frames meanwhile
            wall = time.monotonic() - t0
            states = driver.states - states0
            cpu = _cpu_seconds(demo.pid) - cpu0
            ctl = sum(_cpu_seconds(p) for p in controller) - ctl0
            browser.close()
        with counter.lock:
            plot_rates = sorted(n / wall for n in counter.plot_frames.values())
            result.update(
                state_hz=round(states / wall, 1),
                frames_hz=round(counter.frames / wall, 1),
                kbytes_per_s=round(counter.bytes / wall / 1e3, 1),
                scene_hz=round(counter.scene_frames / wall, 1),
                plots=len(counter.plot_uuids),
                plot_hz_min=round(plot_rates[0], 1) if plot_rates else 0.0,
                plot_hz_max=round(plot_rates[-1], 1) if plot_rates else 0.0,
                plots_updated=len(plot_rates),
                console_cpu_cores=round(cpu / wall, 3),
                controller_cpu_cores=round(ctl / wall, 3),
                message_types=dict(counter.message_types.most_common(8)),
            )
        result["modes"] = driver.modes
        result["events"] = list(driver.link.events)[-3:]
        result["targets"] = TARGETS
    finally:
        driver.close()
        if demo.poll() is None:
            demo.send_signal(signal.SIGINT)
            try:
                demo.wait(20.0)
            except subprocess.TimeoutExpired:
                demo.kill()
                demo.wait()
    return result
