"""``omnisurf console``: the browser operator console, a viser server joined to a controller
over Zenoh.

Threads: Zenoh's (state, status, event callbacks: they only store the newest message), viser's
(GUI callbacks: lease, mode queries, operator commands while Enable is held), the link's lease
renewal and round-trip probe, a gamepad reader when ``/dev/input/js*`` exists, and the app's
own loop (``ConsoleApp.run``): the scene (robot, contact, suggestion arrow), the coverage
accumulation, the gamepad commands, the release watch and the status-flag hysteresis at
``SCENE_HZ``, the plots (force, base velocity, tilt, trace on the surface) at ``PLOT_HZ``, the
coverage paint at ``COVERAGE_HZ``, the status text and gauges at ``STATUS_HZ``, the description
fetched once the controller answers.
"""

from __future__ import annotations

import logging
import threading
import time

import viser

from console import gamepad
from console.command_seat import input_handles
from console.controls import Controls
from console.coverage_view import CoverageView
from console.credential import new_credential
from console.dexterity_view import DexterityView
from console.handshake import TOKEN_PARAM, url_host
from console.link import ControllerLink
from console.plot import ConsolePlots
from console.replay_panel import ReplayPanel
from console.security import is_loopback, secure_viser_server, tls_context
from console.trace_view import TracePlot
from console.trajectory_panel import TrajectoryPanel
from console.tuning import TuningPanel
from console.view import SceneView
from transport.wire import keys

log = logging.getLogger(__name__)

SCENE_HZ = 40.0  # loop rate: scene, release watch, gamepad
PLOT_HZ = 12.0  # plots, trace (the browser target is >= 10 Hz)
COVERAGE_HZ = 3.0
STATUS_HZ = 5.0
DESCRIPTION_RETRY = 1.0  # [s] between description queries until one is answered


class ConsoleApp:
    """One console: a viser server, its controls, scene and plot, and the controller link.

    Args:
        connect: Zenoh endpoints of the controller, e.g. ``["tcp/127.0.0.1:7447"]``.
        robot: robot name of the keys ``omnisurf/<robot>/``.
        host: address the web server binds (127.0.0.1 by default: viser has no auth).
        port: web server port.
        credential: token the browser exchanges for a session (at least 128 bits:
            ``console.credential``); beyond loopback, one is generated when none is given
            (``generated_credential``, and ``login_url`` holds it). See ``console.security``.
        allowed_origins: further accepted websocket origins, e.g. ``https://robot-pc:8080``.
        zenoh_config: a full Zenoh config file (TLS, credentials: docs/deployment.md).
        gamepad: a joystick device to read (``/dev/input/js0``), ``"auto"`` for the first
            ``/dev/input/js*`` if any, None for none.
        tls_cert: PEM certificate (chain) to serve https and wss with, with ``tls_key``.
        tls_key: its PEM private key.
        insecure: allow beyond loopback without TLS (plain HTTP: a warning).
        replay: join a replay (``omnisurf replay``) of ``robot`` instead of its controller: the
            keys under ``omnisurf_replay/<robot>/``, the replay panel, commands off for good.
    """

    def __init__(
        self,
        connect: list[str],
        robot: str = "sim",
        host: str = "127.0.0.1",
        port: int = 8080,
        credential: str | None = None,
        allowed_origins: list[str] | None = None,
        zenoh_config: str | None = None,
        gamepad: str | None = "auto",
        tls_cert: str | None = None,
        tls_key: str | None = None,
        insecure: bool = False,
        replay: bool = False,
    ) -> None:
        if (tls_cert is None) != (tls_key is None):
            raise ValueError("TLS needs both --tls-cert and --tls-key")
        tls = tls_context(tls_cert, tls_key) if tls_cert and tls_key else None
        self.generated_credential = not credential and not is_loopback(host)
        if self.generated_credential:
            credential = new_credential()
        self.server: viser.ViserServer = secure_viser_server(
            host,
            port,
            credential,
            allowed_origins or (),
            tls=tls,
            insecure=insecure,
            label="omnisurf console",
        )
        root = keys.REPLAY_ROOT if replay else keys.ROOT
        self.link = ControllerLink(robot, connect, config_file=zenoh_config, root=root)
        self.server.gui.configure_theme(control_width="large")
        # Over the operator's shoulder: behind and beside the robot (at the origin, facing +x,
        # where the scenarios put the work), looking at the tool's side of the surface [m, odom].
        self.server.initial_camera.position = (-0.7, -1.4, 1.7)
        self.server.initial_camera.look_at = (1.0, 0.15, 0.9)
        self.controls = Controls(self.server, self.link)
        # Right below the Mode folder: the path its Teleop/Auto button starts.
        order = self.controls.mode_folder.order + 0.5
        self.trajectory = TrajectoryPanel(self.server, self.link, order=order)
        self.controls.trajectory = self.trajectory
        self.tuning = TuningPanel(self.server, self.link)
        operator_controls = [self.controls, self.trajectory, self.tuning]
        # A watching tab changes neither the path nor the tuning (console.command_seat).
        self.controls.seat.guard(input_handles([self.trajectory, self.tuning]))
        # Only a console asked to join a replay listens to one (console.replay_panel).
        self.replay = (
            ReplayPanel(
                self.server, self.link, operator_controls, never_disabled=[self.controls.estop]
            )
            if replay
            else None
        )
        self.plot = ConsolePlots(self.server)
        self.view = SceneView(self.server)
        self.dexterity = DexterityView(self.server)
        self.coverage = CoverageView(self.server)
        self.trace = TracePlot(self.server)
        self.controls.status_lines.append(lambda: self.coverage.status_line)
        self.gamepad = _open_gamepad(gamepad, self.link)
        scheme = "https" if tls is not None else "http"
        self.url = f"{scheme}://{url_host(host)}:{self.server.get_port()}"
        # The page that exchanges the credential for a session cookie (then drops it from the
        # address bar); None when no credential is needed.
        self.login_url = f"{self.url}/?{TOKEN_PARAM}={credential}" if credential else None

    def run(self, stop: threading.Event) -> None:
        """Opens the link and updates the GUI until ``stop`` is set; closes everything."""
        self.link.open()
        if self.replay is not None:
            self.replay.open()
        next_plot = next_status = next_description = next_coverage = 0.0
        next_scene = time.monotonic()
        try:
            # Deadline pacing: the period holds whatever the work took.
            while not stop.wait(max(0.0, next_scene - time.monotonic())):
                now = time.monotonic()
                next_scene = max(next_scene + 1.0 / SCENE_HZ, now)
                if self.replay is not None:
                    self.replay.update(now)
                # The gamepad's deadman as of its last tick: no heartbeat over its stream.
                self.controls.watch_release(self.gamepad is not None and self.gamepad.enabled)
                if self.gamepad is not None:
                    self.gamepad.tick()
                state = self.link.state
                # A seek in a replay: what was drawn is of another time.
                if self.replay is not None and self.replay.take_rewind(state):
                    self.forget_samples()
                self.view.update(state)
                self.dexterity.update_arrow(state)
                self.coverage.observe(state)
                self.plot.add(state)
                self.trace.add(state)
                self.controls.observe_flags(state, now)
                if self.link.description is None and now >= next_description:
                    next_description = now + DESCRIPTION_RETRY
                    description = self.link.fetch_description(timeout=0.5)
                    if description is not None:
                        self.view.set_robot(description.mjcf)
                        shapes = self.view.set_surfaces(description.scenario_toml)
                        self.coverage.set_surfaces(shapes)
                        self.trace.set_surfaces(shapes)
                        self.tuning.set_params(description.params_toml)
                        self.dexterity.set_params(description.params_toml)
                if now >= next_plot:
                    next_plot = max(next_plot + 1.0 / PLOT_HZ, now - 1.0 / PLOT_HZ)
                    self.plot.redraw()
                    self.trace.redraw()
                if now >= next_coverage:
                    next_coverage = max(next_coverage + 1.0 / COVERAGE_HZ, now - 1.0 / COVERAGE_HZ)
                    self.coverage.redraw()
                if now >= next_status:
                    next_status = max(next_status + 1.0 / STATUS_HZ, now - 1.0 / STATUS_HZ)
                    self.controls.refresh()
                    self.dexterity.refresh(state)
        finally:
            if self.replay is not None:
                self.replay.close()
            if self.gamepad is not None:
                self.gamepad.reader.stop()
            self.link.close()
            self.server.stop()

    def forget_samples(self) -> None:
        """Empties the plots, the trace (plot and scene) and the coverage: after a seek in a
        replay they would mix two stretches of the recording. The state in hand is drawn again
        (it may be the first from the new position); one from before the seek is forgotten in
        turn when the older one after it arrives (``ReplayPanel.take_rewind``)."""
        self.plot.clear()
        self.trace.clear()
        self.view.clear_trace()
        self.coverage.reset()


def _open_gamepad(device: str | None, link: ControllerLink) -> gamepad.GamepadDriver | None:
    """The gamepad driver of ``device`` (``"auto"``: the first ``/dev/input/js*``), or None when
    there is none or it cannot be opened."""
    path = gamepad.find_device() if device == "auto" else device
    if path is None:
        return None
    try:
        reader = gamepad.GamepadReader(path).start()
    except OSError as exc:
        log.warning("console: gamepad %s not opened: %s", path, exc)
        return None
    log.info("console: gamepad %s", path)
    return gamepad.GamepadDriver(reader, link)
