"""``omnisurf console``: the browser operator console, a viser server joined to a controller
over Zenoh.

Threads: Zenoh's (state, status, event callbacks: they only store the newest message), viser's
(GUI callbacks: lease, mode queries, operator commands while Enable is held) and the app's
own loop (``ConsoleApp.run``): the scene, the release watch and the status-flag hysteresis at
``SCENE_HZ``, the plots (force, base velocity, tilt) at ``PLOT_HZ``, the status text at
``STATUS_HZ``, the description fetched once the controller answers.
"""

from __future__ import annotations

import logging
import threading
import time

import viser

from console.controls import Controls
from console.link import ControllerLink
from console.plot import ConsolePlots
from console.security import secure_viser_server
from console.tuning import TuningPanel
from console.view import SceneView

log = logging.getLogger(__name__)

SCENE_HZ = 20.0  # loop rate: scene, release watch
PLOT_HZ = 10.0
STATUS_HZ = 5.0
DESCRIPTION_RETRY = 1.0  # [s] between description queries until one is answered


class ConsoleApp:
    """One console: a viser server, its controls, scene and plot, and the controller link.

    Args:
        connect: Zenoh endpoints of the controller, e.g. ``["tcp/127.0.0.1:7447"]``.
        robot: robot name of the keys ``omnisurf/<robot>/``.
        host: address the web server binds (127.0.0.1 by default: viser has no auth).
        port: web server port.
        credential: token the browser must present (required beyond loopback); see
            ``console.security``.
        allowed_origins: further accepted websocket origins, e.g. ``http://robot-pc:8080``.
        zenoh_config: a full Zenoh config file (TLS, credentials: docs/deployment.md).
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
    ) -> None:
        self.server: viser.ViserServer = secure_viser_server(
            host, port, credential, allowed_origins or (), label="omnisurf console"
        )
        self.link = ControllerLink(robot, connect, config_file=zenoh_config)
        self.server.gui.configure_theme(control_width="large")
        self.server.initial_camera.position = (2.2, -2.4, 1.8)  # odom [m], robot at the origin
        self.server.initial_camera.look_at = (0.5, 0.0, 0.7)
        self.controls = Controls(self.server, self.link)
        self.tuning = TuningPanel(self.server, self.link)
        self.plot = ConsolePlots(self.server)
        self.view = SceneView(self.server)
        self.url = f"http://{host}:{self.server.get_port()}"

    def run(self, stop: threading.Event) -> None:
        """Opens the link and updates the GUI until ``stop`` is set; closes everything."""
        self.link.open()
        next_plot = next_status = next_description = 0.0
        try:
            while not stop.wait(1.0 / SCENE_HZ):
                now = time.monotonic()
                self.controls.watch_release()
                state = self.link.state
                self.view.update(state)
                self.plot.add(state)
                self.controls.observe_flags(state, now)
                if self.link.description is None and now >= next_description:
                    next_description = now + DESCRIPTION_RETRY
                    description = self.link.fetch_description(timeout=0.5)
                    if description is not None:
                        self.view.set_robot(description.mjcf)
                        self.view.set_surfaces(description.scenario_toml)
                        self.tuning.set_params(description.params_toml)
                if now >= next_plot:
                    next_plot = now + 1.0 / PLOT_HZ
                    self.plot.redraw()
                if now >= next_status:
                    next_status = now + 1.0 / STATUS_HZ
                    self.controls.refresh()
        finally:
            self.link.close()
            self.server.stop()
