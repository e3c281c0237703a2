"""Service commands: the headless controller service (``omnisurf controller``) on the simulated
or the real robot."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from omnisurf_cli.app import SCENARIO_OPTION, app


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
        "--zenoh-config: tcp/127.0.0.1:7447).",
    ),
    connect: list[str] = typer.Option([], "--connect", help="Zenoh endpoint to connect to."),
    zenoh_config: Path | None = typer.Option(
        None, "--zenoh-config", exists=True, dir_okay=False, help="Zenoh JSON5 config file."
    ),
    config: Path | None = typer.Option(
        None, "--config", exists=True, dir_okay=False, help="Controller parameters TOML."
    ),
    namespace: str = typer.Option(
        "", "--namespace", help="--target ros: the bridge's namespace option (keys NS/...)."
    ),
    joint_prefix: str = typer.Option(
        "", "--joint-prefix", help="--target ros: prefix of the arm joint names."
    ),
    wrench_is_reaction: bool = typer.Option(
        False,
        "--wrench-is-reaction",
        help="--target ros: the driver's wrench is what the tool applies (negate it).",
    ),
    stale_after: float = typer.Option(
        0.050,
        "--stale-after",
        min=0.001,
        help="--target ros: joint states or wrench older than this [s] (receive time) and "
        "without a new sample for --stale-ticks ticks are a fault.",
    ),
    stale_ticks: int = typer.Option(
        10, "--stale-ticks", min=1, help="--target ros: see --stale-after."
    ),
    odom_stale_after: float = typer.Option(
        0.1,
        "--odom-stale-after",
        min=0.01,
        help="--target ros: odometry older than this [s] is a fault.",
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
    """Runs the controller service: the 500 Hz control loop served over Zenoh until SIGINT or
    SIGTERM (then it retracts if in contact, stops and exits 0). The session is recorded to
    MCAP (commands as received, every tick's feedback and commands, state, status, events)."""
    import logging

    from controller.errors import ParameterError
    from sim.errors import SimError
    from sim.service_target import DEFAULT_SCENARIO, build_sim_target
    from transport.wire.errors import TransportError
    from transport.wire.keys import check_name

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    options = {
        k: str(v)
        for k, v in locals().items()
        if k in _OPTIONS and not (k == "record_dir" and no_record)
    }
    record_to = None if no_record else record_dir
    if target == "ros":
        _controller_ros(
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
            state_rate,
            record_to,
            options,
            bool(tare),
        )
        return
    if target != "sim":
        typer.echo(f"error: --target {target!r}: allowed sim or ros", err=True)
        raise typer.Exit(2)
    if not (listen or connect or zenoh_config):
        listen = ["tcp/127.0.0.1:7447"]
    try:
        check_name("robot name", robot)
        sim = build_sim_target(scenario or DEFAULT_SCENARIO, config)
    except (SimError, ParameterError, TransportError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    try:
        _serve_sim(sim, robot, listen, connect, zenoh_config, state_rate, record_to, options, tare)
    finally:
        sim.close()  # the world's process


def _serve_sim(
    sim: Any,
    robot: str,
    listen: list[str],
    connect: list[str],
    zenoh_config: Path | None,
    state_rate: float,
    record_to: Path | None,
    options: dict[str, str],
    tare: bool | None,
) -> None:
    """The service on a built ``SimTarget`` until SIGINT or SIGTERM (the caller closes it)."""
    import signal
    import sys
    import threading

    from transport.service.controller_service import ControllerService
    from transport.wire.errors import TransportError
    from transport.wire.session import open_session

    # Before the session: a Zenoh session left open would keep the process alive on an error.
    recording = _open_recording(
        record_to,
        robot,
        "sim",
        sim.loop.tracker.params,
        sim.scenario.name,
        sim.scenario_toml,
        options,
        mjcf=sim.mjcf,
    )
    try:
        session = open_session(listen=listen, connect=connect, config_file=zenoh_config)
    except (TransportError, ValueError) as exc:
        _close_recording(recording)
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    # The loop thread shares the GIL with Zenoh callbacks and the publishers: hand it over
    # sooner than the default 5 ms so a waiting 2 ms tick is not held up by another thread.
    sys.setswitchinterval(0.0005)
    try:
        service = ControllerService(
            sim.loop,
            session,
            robot,
            mjcf=sim.mjcf,
            scenario_toml=sim.scenario_toml,
            target="sim",
            state_decimation=max(1, round(500.0 / state_rate)),
            recording=recording,
        )
    except BaseException:
        _close_recording(recording)  # its footer: the file stays readable
        session.close()
        raise
    try:
        service.start()
        if tare is None or tare:
            # The sensor's bias (up to 4 N, 0.3 N·m on a UR5e) would otherwise hold the tool
            # tilted by tens of degrees; an approach asked for meanwhile waits for the tare.
            sim.loop.submit_tare()
        typer.echo(
            f"omnisurf controller {service.controller_id}: robot {robot!r}, target sim, "
            f"listen {listen}, connect {connect}; SIGINT or SIGTERM stops it",
            err=True,
        )
        while not stop.wait(0.1) and not service.failed.is_set():
            pass
        service.stop()
    finally:
        _close_recording(service.recording)
        session.close()
    if service.failed.is_set():
        typer.echo(f"error: the control loop stopped: {service.loop_error}", err=True)
        raise typer.Exit(1)
    stats = sim.loop.stats
    typer.echo(f"stopped after {stats.ticks} ticks, {stats.overruns} overruns", err=True)


def _controller_ros(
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
    state_rate: float,
    record_to: Path | None,
    options: dict[str, str],
    tare: bool = False,
) -> None:
    """``controller --target ros``: the service on ``RosRobot``, one Zenoh session for the
    bridge side and the console side."""
    import logging
    import signal
    import sys
    import threading
    import time

    from controller import description
    from controller.configuration import RobotModel
    from controller.errors import ParameterError
    from controller.params import ControllerParams
    from controller.tracker import SurfaceTracker
    from sim.service_target import load_params_file
    from transport.ros_gateway.loop import RosControlLoop
    from transport.ros_gateway.robot import RosRobot, RosRobotConfig
    from transport.service.controller_service import ControllerService
    from transport.wire.errors import TransportError
    from transport.wire.keys import RosTopics, check_name
    from transport.wire.session import open_session

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if not (listen or connect or zenoh_config):
        connect = ["tcp/127.0.0.1:7448"]
    try:
        check_name("robot name", robot)
        params = ControllerParams()
        if config is not None:
            params = load_params_file(config, params)
        topics = RosTopics(namespace=namespace)
        session = open_session(listen=listen, connect=connect, config_file=zenoh_config)
    except (ParameterError, TransportError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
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
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    sys.setswitchinterval(0.0005)
    service = recording = None
    try:
        typer.echo(f"omnisurf controller: waiting for the robot on {connect or listen}", err=True)
        while not ros.wait_ready(1.0):
            if stop.is_set():
                return
        mjcf = Path(model.path or description.MJCF_PATH).read_text()
        recording = _open_recording(record_to, robot, "ros", params, "", "", options, mjcf=mjcf)
        service = ControllerService(
            loop,
            session,
            robot,
            mjcf=mjcf,
            target="ros",
            state_decimation=max(1, round(500.0 / state_rate)),
            recording=recording,
        )
        ros.on_fault, ros.on_clear = service.on_robot_fault, service.on_robot_clear
        loop.on_event = service.emit
        service.start()
        if tare:
            loop.submit_tare()
        typer.echo(
            f"omnisurf controller {service.controller_id}: robot {robot!r}, target ros, "
            f"namespace {namespace!r}, listen {listen}, connect {connect}; SIGINT or SIGTERM "
            "stops it",
            err=True,
        )
        while not stop.wait(0.1) and not service.failed.is_set():
            pass
        service.stop()
    finally:
        _close_recording(recording)  # also when the service could not be built
        ros.close()
        session.close()
    if service is not None and service.failed.is_set():
        typer.echo(f"error: the control loop stopped: {service.loop_error}", err=True)
        raise typer.Exit(1)
    stats = loop.stats
    typer.echo(f"stopped after {stats.ticks} ticks, {stats.overruns} overruns", err=True)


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
