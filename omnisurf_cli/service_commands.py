"""Service commands: the headless controller service (``omnisurf controller``) on the simulated
or the real robot.

One lifecycle (``_serve``) for both targets: signal handlers, thread switch interval, the wait
for the robot, the recording, the service, the wait for a stop and the summary. A target only
builds its robot, control loop and Zenoh session (``_sim_target``, ``_ros_target``)."""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from omnisurf_cli.app import SCENARIO_OPTION, FieldDefault, app

if TYPE_CHECKING:
    from transport.service.controller_service import ControllerService


def _ros_config() -> Any:
    # lazy: read for `omnisurf controller` and its --help only, never for `omnisurf --help`
    from transport.ros_gateway.config import RosRobotConfig

    return RosRobotConfig()


@app.command("controller")
def controller(
    target: str = typer.Option(
        "sim", "--target", help="Robot to drive: sim (MuJoCo world) or ros (zenoh-bridge-ros2dds)."
    ),
    scenario: Path | None = SCENARIO_OPTION,
    robot: str = typer.Option("sim", "--robot", help="Robot name of the keys omnisurf/<NAME>/."),
    listen: list[str] = typer.Option(
        [],
        "--listen",
        help="Zenoh endpoint to listen on, repeatable (default, with no --connect or "
        "--zenoh-config: tcp/127.0.0.1:7447 on sim; none on ros).",
    ),
    connect: list[str] = typer.Option(
        [],
        "--connect",
        help="Zenoh endpoint to connect to, repeatable (default, with no --listen or "
        "--zenoh-config: tcp/127.0.0.1:7448 on ros, the bridge; none on sim).",
    ),
    zenoh_config: Path | None = typer.Option(
        None, "--zenoh-config", exists=True, dir_okay=False, help="Zenoh JSON5 config file."
    ),
    config: Path | None = typer.Option(
        None, "--config", exists=True, dir_okay=False, help="Controller parameters TOML."
    ),
    namespace: str = typer.Option(
        ...,
        "--namespace",
        default_factory=FieldDefault(_ros_config, "topics.namespace"),
        help="--target ros: the bridge's namespace option (keys NS/...).",
    ),
    joint_prefix: str = typer.Option(
        ...,
        "--joint-prefix",
        default_factory=FieldDefault(_ros_config, "joint_prefix"),
        help="--target ros: prefix of the arm joint names.",
    ),
    wrench_is_reaction: bool = typer.Option(
        ...,
        "--wrench-is-reaction",
        default_factory=FieldDefault(_ros_config, "wrench_is_reaction"),
        show_default=False,
        help="--target ros: the driver's wrench is what the tool applies (negate it).",
    ),
    stale_after: float = typer.Option(
        ...,
        "--stale-after",
        default_factory=FieldDefault(_ros_config, "stale_after"),
        min=0.001,
        help="--target ros: joint states or wrench older than this \\[s] (receive time) and "
        "without a new sample for --stale-ticks ticks are a fault.",
    ),
    stale_ticks: int = typer.Option(
        ...,
        "--stale-ticks",
        default_factory=FieldDefault(_ros_config, "stale_ticks"),
        min=1,
        help="--target ros: see --stale-after.",
    ),
    odom_stale_after: float = typer.Option(
        ...,
        "--odom-stale-after",
        default_factory=FieldDefault(_ros_config, "odom_stale_after"),
        min=0.01,
        help="--target ros: odometry older than this \\[s] is a fault.",
    ),
    state_rate: float = typer.Option(
        100.0,
        "--state-rate",
        min=10.0,
        max=500.0,
        help="Controller state publication rate [Hz] (a decimation of the 500 Hz loop: a "
        "missed period delays the next state).",
    ),
    record_dir: Path = typer.Option(
        Path("recordings"),
        "--record-dir",
        file_okay=False,
        help="Folder of the session recordings: one MCAP file per run, "
        "<robot>-<target>-<YYYYmmdd-HHMMSS>.mcap.",
    ),
    no_record: bool = typer.Option(False, "--no-record", help="Do not record the session."),
    tare: bool | None = typer.Option(
        None,
        "--tare/--no-tare",
        help="Tare the F/T sensor when the service starts, the tool free "
        "(default: yes on sim, no on ros, where the console's Tare does it).",
    ),
) -> None:
    """Runs the controller service: the 500 Hz control loop over Zenoh.

    It runs until SIGINT or SIGTERM, then retracts if in contact, stops and
    exits 0 (1 if the control loop died, 2 for a bad option or file).

    --target sim drives a scenario's MuJoCo world in real time; --target ros
    the real robot through zenoh-bridge-ros2dds (it waits for the robot's
    joint states and wrench first, and loads no MuJoCo).

    The session is recorded to MCAP: the commands as received, every tick's
    feedback and commands, the state, the status and the events.
    """
    # lazy: keeps `omnisurf --help` from loading the controller and Zenoh
    import logging

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    options = {
        k: str(v)
        for k, v in locals().items()
        if k in _OPTIONS and not (k == "record_dir" and no_record)
    }
    if target == "ros":
        if not (listen or connect or zenoh_config):
            connect = ["tcp/127.0.0.1:7448"]
        built = _ros_target(
            robot,
            listen,
            connect,
            zenoh_config,
            config,
            namespace,
            joint_prefix,
            wrench_is_reaction,
            stale_after,
            stale_ticks,
            odom_stale_after,
        )
    elif target == "sim":
        if not (listen or connect or zenoh_config):
            listen = ["tcp/127.0.0.1:7447"]
        built = _sim_target(robot, scenario, listen, connect, zenoh_config, config)
    else:
        typer.echo(f"error: --target {target!r}: allowed sim or ros", err=True)
        raise typer.Exit(2)
    _serve(
        built,
        robot,
        listen,
        connect,
        state_rate,
        None if no_record else record_dir,
        options,
        tare,
    )


_OPTIONS = (
    "target",
    "scenario",
    "robot",
    "listen",
    "connect",
    "zenoh_config",
    "config",
    "namespace",
    "joint_prefix",
    "wrench_is_reaction",
    "stale_after",
    "stale_ticks",
    "odom_stale_after",
    "state_rate",
    "record_dir",
)


def _ready(stop: threading.Event) -> bool:
    return True


def _no_hooks(service: Any) -> None:
    return None


@dataclass
class _Target:
    """What ``_serve`` runs the service on, built by ``_sim_target`` or ``_ros_target``.

    Attributes:
        name: ``sim`` or ``ros`` (the service's target, the recording's name).
        loop: the control loop (``ControlLoop`` or ``RosControlLoop``).
        session: the open Zenoh session, of the robot's side and the console's.
        mjcf: the robot description, MJCF text.
        close: closes the robot (the world's process, the bridge subscriptions), then the session.
        tare: tare the sensor at start when neither --tare nor --no-tare is given.
        scenario_name: the scenario's name, for the recording ("" on the real robot).
        scenario_toml: the scenario's TOML text ("" on the real robot).
        banner: words of the start line after the target, e.g. ``namespace 'ns', ``.
        wait_ready: waits for the robot; False: ``stop`` was set meanwhile.
        attach: connects the robot's and the loop's callbacks to the built service.
    """

    name: str
    loop: Any
    session: Any
    mjcf: str
    close: Callable[[], None]
    tare: bool
    scenario_name: str = ""
    scenario_toml: str = ""
    banner: str = ""
    wait_ready: Callable[[threading.Event], bool] = _ready
    attach: Callable[[Any], None] = _no_hooks


def _sim_target(
    robot: str,
    scenario: Path | None,
    listen: list[str],
    connect: list[str],
    zenoh_config: Path | None,
    config: Path | None,
) -> _Target:
    """``--target sim``: a scenario's MuJoCo world in its own process, paced in real time."""
    # lazy: the simulator (MuJoCo) only for --target sim
    from controller.errors import ParameterError
    from sim.errors import SimError
    from sim.service_target import DEFAULT_SCENARIO, build_sim_target
    from transport.wire.errors import TransportError
    from transport.wire.keys import check_name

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

    return _Target(
        name="sim",
        loop=sim.loop,
        session=session,
        mjcf=sim.mjcf,
        close=close,
        # The sensor's bias (up to 4 N, 0.3 N·m on a UR5e) would otherwise hold the tool
        # tilted by tens of degrees; an approach asked for meanwhile waits for the tare.
        tare=True,
        scenario_name=sim.scenario.name,
        scenario_toml=sim.scenario_toml,
    )


def _ros_target(
    robot: str,
    listen: list[str],
    connect: list[str],
    zenoh_config: Path | None,
    config: Path | None,
    namespace: str,
    joint_prefix: str,
    wrench_is_reaction: bool,
    stale_after: float,
    stale_ticks: int,
    odom_stale_after: float,
) -> _Target:
    """``--target ros``: ``RosRobot`` over the bridge's keys, one Zenoh session for the bridge
    side and the console side. Imports nothing of ``sim``: the real robot's path loads no
    MuJoCo."""
    # lazy: the real robot's modules only for --target ros
    import time

    from controller import description
    from controller.configuration import RobotModel
    from controller.errors import ParameterError
    from controller.params import ControllerParams, load_params_file
    from controller.tracker import SurfaceTracker
    from transport.ros_gateway.config import RosRobotConfig
    from transport.ros_gateway.loop import RosControlLoop
    from transport.ros_gateway.robot import RosRobot
    from transport.wire.errors import TransportError
    from transport.wire.keys import RosTopics, check_name

    try:
        check_name("robot name", robot)
        params = ControllerParams()
        if config is not None:
            params = load_params_file(config, params)
        topics = RosTopics(namespace=namespace)
    except (ParameterError, TransportError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    session = _open_session_or_exit(listen, connect, zenoh_config)
    try:
        clock = time.monotonic
        cfg = RosRobotConfig(
            topics=topics,
            joint_prefix=joint_prefix,
            wrench_is_reaction=wrench_is_reaction,
            stale_after=stale_after,
            stale_ticks=stale_ticks,
            odom_stale_after=odom_stale_after,
        )
        ros = RosRobot(session, cfg, clock=clock)
        model = RobotModel()
        loop = RosControlLoop(SurfaceTracker(params, model), ros, clock=clock)
        mjcf = Path(model.path or description.MJCF_PATH).read_text()
    except BaseException:
        session.close()
        raise

    def wait_ready(stop: threading.Event) -> bool:
        typer.echo(f"omnisurf controller: waiting for the robot on {connect or listen}", err=True)
        while not ros.wait_ready(1.0):
            if stop.is_set():
                return False
        return True

    def attach(service: Any) -> None:
        ros.on_fault, ros.on_clear = service.on_robot_fault, service.on_robot_clear
        loop.on_event = service.emit

    def close() -> None:
        ros.close()
        session.close()

    return _Target(
        name="ros",
        loop=loop,
        session=session,
        mjcf=mjcf,
        close=close,
        tare=False,  # the console's Tare does it, the tool free
        banner=f"namespace {namespace!r}, ",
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


def _serve(
    target: _Target,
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
            scenario_toml=target.scenario_toml,
            target=target.name,
            state_decimation=max(1, round(500.0 / state_rate)),
            recording=recording,
        )
        target.attach(service)
        service.start()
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
    typer.echo(
        f"recorded {recording.ticks} ticks to {recording.path} ({recording.dropped} dropped, "
        f"{recording.failed} failed to encode)",
        err=True,
    )
