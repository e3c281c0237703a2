"""The controller service's lifecycle, one for both targets (``serve``: signal handlers,
thread switch interval, the wait for the robot, the recording, the service, the wait for a stop
and the summary), and the two targets it runs on: ``sim_target`` and ``ros_target`` only build
the robot, the control loop and the Zenoh session."""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

if TYPE_CHECKING:
    from transport.service.controller_service import ControllerService


# A target's defaults: the robot is ready at once and has no callbacks (the simulated one).
def _ready(stop: threading.Event) -> bool:
    return True


def _no_hooks(service: Any) -> None:
    return None


@dataclass
class ServiceTarget:
    """What ``serve`` runs the service on, built by ``sim_target`` or ``ros_target``.

    Attributes:
        name: ``sim`` or ``ros`` (the service's target, the recording's name).
        robot: the robot name of the keys ``omnisurf/<robot>/``.
        loop: the control loop (``ControlLoop`` or ``RosControlLoop``).
        session: the open Zenoh session, of the robot's side and the console's.
        mjcf: the robot description, MJCF text.
        close: closes the robot (the world's process, the bridge subscriptions), then the session.
        tare: tare the sensor at start when neither --tare nor --no-tare is given.
        scenario_name: the scenario's name, for the recording ("" on the real robot).
        scenario_toml: the scenario's TOML text ("" on the real robot), as recorded.
        description_toml: the scenario's TOML text as consoles get it (mesh paths cut to their
            file names: ``transport.wire.surface_schema.shared_scenario_toml``).
        banner: words of the start line after the target, e.g. ``namespace 'ns', ``.
        wait_ready: waits for the robot; False: ``stop`` was set meanwhile.
        attach: connects the robot's and the loop's callbacks to the built service.
    """

    name: str
    robot: str
    loop: Any
    session: Any
    mjcf: str
    close: Callable[[], None]
    tare: bool
    scenario_name: str = ""
    scenario_toml: str = ""
    description_toml: str = ""
    banner: str = ""
    wait_ready: Callable[[threading.Event], bool] = _ready
    attach: Callable[[Any], None] = _no_hooks


def sim_target(
    robot: str,
    scenario: Path | None,
    listen: list[str],
    connect: list[str],
    zenoh_config: Path | None,
    config: Path | None,
) -> ServiceTarget:
    """``--target sim``: a scenario's MuJoCo world in its own process, paced in real time."""
    # lazy: the simulator (MuJoCo) only for --target sim
    from controller.errors import ParameterError
    from sim.errors import SimError
    from sim.service_target import DEFAULT_SCENARIO, build_sim_target
    from transport.wire.errors import TransportError
    from transport.wire.keys import check_name
    from transport.wire.surface_schema import shared_scenario_toml

    try:
        check_name("robot name", robot)
        sim = build_sim_target(scenario or DEFAULT_SCENARIO, config)
    except (SimError, ParameterError, TransportError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    session = _open_session_or_exit(listen, connect, zenoh_config, on_error=sim.close)

    def close() -> None:
        sim.close()  # the world's process
        session.close()

    return ServiceTarget(
        name="sim",
        robot=robot,
        loop=sim.loop,
        session=session,
        mjcf=sim.mjcf,
        close=close,
        # The sensor's bias (up to 4 N, 0.3 N·m on a UR5e) would otherwise hold the tool
        # tilted by tens of degrees; an approach asked for meanwhile waits for the tare.
        tare=True,
        scenario_name=sim.scenario.name,
        scenario_toml=sim.scenario_toml,
        description_toml=shared_scenario_toml(sim.scenario_toml),
    )


NO_FT = frozenset({"F/T at rest"})  # the tare zeroes and checks the sensor before contact


# Free space a recording needs at start: about 12 minutes at the ~20 MB a minute of 500 Hz
# ticks; a disk that fills later is a fault event and the session goes on unrecorded.
MIN_FREE_BYTES = 256 << 20


def ros_target(
    robot: str | None,
    listen: list[str],
    connect: list[str],
    zenoh_config: Path | None,
    config: Path | None,
    robot_profile: Path | None,
    no_relay: bool,
    stale_after: float,
    stale_ticks: int,
    odom_stale_after: float,
) -> ServiceTarget:
    """``--target ros``: ``RosRobot`` over the bridge's keys as the robot profile says, the
    commands through the safety relay (``--no-relay``: straight to the bridge, with a warning),
    one Zenoh session for the robot's side and the console's. Imports nothing of ``sim``: the
    real robot's path loads no MuJoCo."""
    # lazy: the real robot's modules only for --target ros
    import time

    from controller import description
    from controller.configuration import RobotModel
    from controller.errors import ParameterError
    from controller.params import ControllerParams, load_params_file
    from controller.tracker import SurfaceTracker
    from transport.ros_gateway.config import RosRobotConfig
    from transport.ros_gateway.loop import RosControlLoop
    from transport.ros_gateway.preflight import failures, format_table, run_preflight
    from transport.ros_gateway.robot import RosRobot
    from transport.wire.errors import TransportError
    from transport.wire.keys import check_name, relay_alive
    from transport.wire.robot_profile import load_profile
    from transport.wire.validate import BRIDGE_ROUTE

    try:
        profile = load_profile(robot_profile)
        robot = check_name("robot name", robot or profile.name)
        params = ControllerParams()
        if config is not None:
            params = load_params_file(config, params)
        cfg = RosRobotConfig.from_profile(
            profile,
            relay_robot=None if no_relay else robot,
            stale_after=stale_after,
            stale_ticks=stale_ticks,
            odom_stale_after=odom_stale_after,
        )
    except (ParameterError, TransportError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    if no_relay:
        typer.echo(
            "warning: --no-relay: the commands go straight to the bridge's keys; if this "
            "process dies or hangs the arm keeps its last joint speeds (the UR's "
            "forward_velocity_controller has no timeout): a bench only",
            err=True,
        )
    session = _open_session_or_exit(listen, connect, zenoh_config)
    try:
        ros = RosRobot(session, cfg, clock=(clock := time.monotonic))
        model = RobotModel()
        loop = RosControlLoop(SurfaceTracker(params, model), ros, clock=clock)
        mjcf = Path(model.path or description.MJCF_PATH).read_text()
    except BaseException:
        session.close()
        raise

    def wait_ready(stop: threading.Event) -> bool:
        typer.echo(f"omnisurf controller: waiting for the robot on {connect or listen}", err=True)
        said = ""
        while not ros.wait_ready(1.0):
            fault = ros.fault
            if fault is not None and fault.kind == BRIDGE_ROUTE:
                typer.echo(f"error: {fault.kind}: {fault.reason}; nothing was sent", err=True)
                raise typer.Exit(2)
            why = ros.waiting_for
            if why.split(":", 1)[0] != said:  # once per kind: a staleness text changes each read
                said = why.split(":", 1)[0]
                typer.echo(f"omnisurf controller: not ready: {why}", err=True)
            if stop.is_set():
                return False
        # The same checks as `omnisurf preflight` (but the F/T at rest, which the tare does with
        # the tool in the air): no command until they all pass.
        while failed := failures(
            checks := run_preflight(
                session, profile, robot, listen=1.0, relay_required=not no_relay, skip=NO_FT
            )
        ):
            typer.echo(
                "omnisurf controller: preflight failed (no command until it passes):\n"
                + format_table(failed),
                err=True,
            )
            if stop.wait(2.0):
                return False
        typer.echo(f"omnisurf controller: preflight passed ({len(checks)} checks)", err=True)
        return True

    def attach(service: Any) -> None:
        ros.on_fault, ros.on_clear = service.on_robot_fault, service.on_robot_clear
        loop.on_event = service.emit

    def close() -> None:
        ros.close()
        session.close()

    relay = "no relay" if no_relay else f"relay {relay_alive(robot)}"
    return ServiceTarget(
        name="ros",
        robot=robot,
        loop=loop,
        session=session,
        mjcf=mjcf,
        close=close,
        tare=False,  # the console's Tare does it, the tool free
        banner=f"profile {profile.source}, {relay}, ",
        wait_ready=wait_ready,
        attach=attach,
    )


def _open_session_or_exit(
    listen: list[str],
    connect: list[str],
    zenoh_config: Path | None,
    on_error: Callable[[], None] | None = None,
) -> Any:
    """The Zenoh session; a bad endpoint or config exits 2 (after ``on_error``)."""
    # lazy: Zenoh only for the commands that open a session
    from transport.wire.errors import TransportError
    from transport.wire.session import open_session

    try:
        return open_session(listen=listen, connect=connect, config_file=zenoh_config)
    except (TransportError, ValueError) as exc:
        if on_error is not None:
            on_error()
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


def serve(
    target: ServiceTarget,
    robot: str,
    listen: list[str],
    connect: list[str],
    state_rate: float,
    record_to: Path | None,
    options: dict[str, str],
    tare: bool | None,
) -> None:
    """The service on a built target until SIGINT or SIGTERM; closes the target."""
    # lazy: keeps `omnisurf --help` from loading the service (controller, Zenoh)
    from transport.service.controller_service import ControllerService
    from transport.service.local_control import LocalControlError

    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    # The loop thread shares the GIL with Zenoh callbacks and the publishers: hand it over
    # sooner than the default 5 ms so a waiting 2 ms tick is not held up by another thread.
    sys.setswitchinterval(0.0005)
    service: ControllerService | None = None
    recording = None
    try:
        if not target.wait_ready(stop):
            return
        recording = _open_recording(
            record_to,
            robot,
            target.name,
            target.loop.tracker.params,
            target.scenario_name,
            target.scenario_toml,
            options,
            mjcf=target.mjcf,
        )
        service = ControllerService(
            target.loop,
            target.session,
            robot,
            mjcf=target.mjcf,
            scenario_toml=target.description_toml,
            target=target.name,
            state_decimation=max(1, round(500.0 / state_rate)),
            recording=recording,
        )
        target.attach(service)
        try:
            service.start()
        except LocalControlError as exc:  # another live controller of this robot, this host
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from None
        if target.tare if tare is None else tare:
            target.loop.submit_tare()
        typer.echo(
            f"omnisurf controller {service.controller_id}: robot {robot!r}, target "
            f"{target.name}, {target.banner}listen {listen}, connect {connect}; SIGINT or "
            "SIGTERM stops it",
            err=True,
        )
        while not stop.wait(0.1) and not service.failed.is_set():
            pass
        service.stop()
    finally:
        _close_recording(recording)  # its footer: the file stays readable, also on an error
        target.close()
    if service is not None and service.failed.is_set():
        typer.echo(f"error: the control loop stopped: {service.loop_error}", err=True)
        raise typer.Exit(1)
    stats = target.loop.stats
    typer.echo(f"stopped after {stats.ticks} ticks, {stats.overruns} overruns", err=True)


def _open_recording(
    directory: Path | None,
    robot: str,
    target: str,
    params: Any,
    scenario_name: str,
    scenario_toml: str,
    options: dict[str, str],
    mjcf: str = "",
) -> Any:
    """The session's ``ServiceRecording`` in a new file of ``directory`` (None: none)."""
    if directory is None:
        return None
    # lazy: the MCAP writer only when recording
    from transport.service.recording import ServiceRecording, recording_path

    free = _free_bytes(directory)
    if free < MIN_FREE_BYTES:
        typer.echo(
            f"error: {directory} has {free >> 20} MiB free: recording needs at least "
            f"{MIN_FREE_BYTES >> 20} MiB (free some space, --record-dir elsewhere, or --no-record)",
            err=True,
        )
        raise typer.Exit(2)
    try:
        path = recording_path(directory, robot, target)
        recording = ServiceRecording(
            path,
            robot=robot,
            target=target,
            params=params,
            scenario_name=scenario_name,
            scenario_toml=scenario_toml,
            mjcf=mjcf,
            config=options,
        )
    except OSError as exc:
        typer.echo(f"error: cannot record into {directory}: {exc}", err=True)
        raise typer.Exit(2) from None
    typer.echo(f"recording to {path}", err=True)
    return recording


def _free_bytes(directory: Path) -> int:
    """Free bytes on the file system that holds ``directory`` (or would, once created)."""
    # lazy: only when recording
    import shutil

    place = Path(directory).absolute()
    while not place.exists() and place != place.parent:
        place = place.parent
    return shutil.disk_usage(place).free


def _close_recording(recording: Any) -> None:
    """Finalizes the file (footer, counts) and says where it is."""
    if recording is None:
        return
    # lazy: the MCAP writer only when recording
    from transport.recording.writer import RecorderError

    try:
        recording.close()
    except RecorderError as exc:
        typer.echo(f"error: {exc}", err=True)
        return
    counts = f"{recording.dropped} dropped, {recording.failed} failed to encode"
    typer.echo(f"recorded {recording.ticks} ticks to {recording.path} ({counts})", err=True)
