"""Headless commands: run, plot, ablate, replay and the recording tools."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from omnisurf_cli.app import app, cannot_write, load_or_exit, run_with_progress


@app.command("run")
def run(
    scenario: Path = typer.Argument(..., exists=True, dir_okay=False, help="Scenario TOML file."),
    out: Path = typer.Option(..., "--out", help="Output directory (created)."),
    seed: int | None = typer.Option(None, "--seed", help="Disturbance seed (replaces the file's)."),
    set_: list[str] = typer.Option([], "--set", help="Override a key: key=value (TOML value)."),
    record: bool = typer.Option(
        True, "--record/--no-record", help="Record the session into OUT/session.mcap (MCAP)."
    ),
    world: str = typer.Option(
        "process",
        "--world",
        help="process: the world steps in a child process while the law computes (two cores); "
        "inline: in this process. Same run either way.",
    ),
) -> None:
    """Runs a scenario headless, world and controller in lockstep.

    Writes metrics.json, the plots, the log and the recorded session
    (session.mcap, unless --no-record) into OUT, and prints the metrics.
    """
    # lazy: keeps `omnisurf --help` from loading MuJoCo
    import json
    import signal

    from sim.headless import run_scenario, write_outputs
    from transport.recording.writer import RecorderError

    sc = load_or_exit(scenario, set_, seed)
    _check_world(world)
    recorder = None
    part = out / "session.mcap.part"  # the recording while it is written
    if record:
        from analysis.to_recording import headless_recorder

        out.mkdir(parents=True, exist_ok=True)
        recorder = headless_recorder(part, sc)

    def runner(s, on_progress):  # noqa: ANN001, ANN202
        return run_scenario(s, on_progress=on_progress, recorder=recorder, world=world)

    def interrupt(*_: object) -> None:
        raise KeyboardInterrupt  # SIGTERM as Ctrl-C: the recording is closed below

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        try:
            result = run_with_progress(sc, runner)
        except BaseException:
            if recorder is not None:
                _close_partial(recorder)
            raise
        what = "metrics, plots, log" + (" and the recording" if record else "")
        typer.echo(f"writing {what} into {out} ...", err=True)
        try:
            metrics = write_outputs(result, out, recorder=recorder)  # closes the recording
        except (OSError, RecorderError) as exc:
            if recorder is not None and recorder.recorder.path == part:
                part.unlink(missing_ok=True)  # a recording that could not be finished is none
            cannot_write(out, exc, "the run is deterministic: run it again")
    finally:
        signal.signal(signal.SIGTERM, previous)
    typer.echo(json.dumps(metrics, indent=2))
    typer.echo(
        f"wrote {out}/metrics.json, plots, log" + (" and session.mcap" if record else ""), err=True
    )


def _check_world(world: str) -> None:
    # lazy: keeps `omnisurf --help` from loading MuJoCo
    from sim.headless import WORLD_MODES

    if world not in WORLD_MODES:
        allowed = ", ".join(WORLD_MODES)
        typer.echo(f"error: --world {world!r} is not allowed: one of {allowed}", err=True)
        raise typer.Exit(2)


def _close_partial(recorder: Any) -> None:
    """Closes the recording of a run that stopped early: the ticks so far, with the footer."""
    # lazy: the MCAP writer only when recording
    from transport.recording.writer import RecorderError

    try:
        recorder.close()
    except RecorderError as exc:
        typer.echo(f"error: {exc}", err=True)
        return
    typer.echo(f"stopped: the ticks run so far are in {recorder.recorder.path}", err=True)


@app.command("plot")
def plot(
    file: Path = typer.Argument(..., exists=True, dir_okay=False, help="An MCAP recording."),
    out: Path = typer.Option(..., "--out", help="Output directory (created)."),
) -> None:
    """Writes the plots, metrics and log of a recorded run into OUT.

    The same files as `omnisurf run` writes: exactly the run's figures when
    the recording carries the simulator's truth; from measured data otherwise
    (the figures that need the truth are null).
    """
    # lazy: keeps `omnisurf --help` from loading matplotlib and the recording reader
    import json

    from analysis.from_recording import load_recorded_run, write_recorded_outputs
    from sim.scenario import parse_recorded
    from transport.recording.reader import has_footer, killed_note

    try:
        run_ = load_recorded_run(file, parse_recorded)
    except (OSError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    if not has_footer(file):
        typer.echo(killed_note(file), err=True)
    try:
        metrics = write_recorded_outputs(run_, out)
    except OSError as exc:
        cannot_write(out, exc, "the recording is unchanged: plot it again")
    typer.echo(json.dumps(metrics, indent=2))
    if not run_.has_truth:
        missing = ", ".join(str(k) for k in metrics.get("needs_sim_truth") or [])
        typer.echo(
            f"{file.name} carries no simulator truth (/omnisurf/sim/truth): measured data only; "
            f"these need it and are null: {missing}",
            err=True,
        )
    typer.echo(f"wrote {out}/metrics.json, plots and log", err=True)


@app.command("ablate")
def ablate(
    scenario: Path = typer.Argument(..., exists=True, dir_okay=False, help="Scenario TOML file."),
    out: Path = typer.Option(..., "--out", help="Output directory (created)."),
    seed: int | None = typer.Option(None, "--seed", help="Disturbance seed (replaces the file's)."),
    set_: list[str] = typer.Option([], "--set", help="Override a key: key=value (TOML value)."),
    world: str = typer.Option(
        "process",
        "--world",
        help="process: the world steps in a child process while the law computes (two cores); "
        "inline: in this process. Same run either way.",
    ),
) -> None:
    """Runs a scenario with and without parts of the controller.

    With and without the paper's base shaping, with W (12), and without the
    alignment's curvature feed-forward or drift observer. Writes
    OUT/ablation.json and prints the table.
    """
    # lazy: keeps `omnisurf --help` from loading MuJoCo
    from sim.ablation import ablate as run_ablation
    from sim.ablation import format_table
    from sim.headless import run_scenario

    load_or_exit(scenario, set_, seed)  # refuse a bad file before any run
    _check_world(world)

    def runner(s, on_progress):  # noqa: ANN001, ANN202
        return run_scenario(s, on_progress=on_progress, world=world)

    try:
        results = run_ablation(
            scenario,
            out,
            lambda sc, name: run_with_progress(sc, runner, label=name),
            set_,
            seed,
        )
    except OSError as exc:
        cannot_write(out, exc, "the runs are deterministic: run it again")
    typer.echo(format_table(results))


recording_app = typer.Typer(help="Session recordings (MCAP, profile ros2).")
app.add_typer(recording_app, name="recording")


@recording_app.command("info")
def recording_info_command(
    file: Path = typer.Argument(..., exists=True, dir_okay=False, help="An MCAP recording."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
) -> None:
    """Prints a recording's duration, channels and metadata.

    Each channel with its message count and rate; --json for the same as JSON.
    """
    # lazy: keeps `omnisurf --help` from loading the MCAP reader
    import json

    from transport.recording.reader import RecordingError, format_info, recording_info

    try:
        info = recording_info(file)
    except (OSError, RecordingError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    typer.echo(json.dumps(info, indent=2) if as_json else format_info(info))


@recording_app.command("export")
def recording_export_command(
    file: Path = typer.Argument(..., exists=True, dir_okay=False, help="An MCAP recording."),
    csv_dir: Path = typer.Option(..., "--csv", help="Folder of the CSV files (created)."),
    topic: list[str] = typer.Option([], "--topic", help="Only this topic, repeatable."),
) -> None:
    """Writes one CSV file per channel of a recording into DIR.

    Columns: log_time_s, then the message's fields flattened (nested with
    '.', arrays as name\\[i]).
    """
    # lazy: keeps `omnisurf --help` from loading the MCAP reader
    from transport.recording.export import export_csv, stderr_progress
    from transport.recording.reader import RecordingError, has_footer, killed_note

    try:
        exports = export_csv(file, csv_dir, topics=topic or None, progress=stderr_progress())
    except (OSError, RecordingError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    typer.echo("", err=True)
    if not has_footer(file):
        typer.echo(killed_note(file), err=True)
    for ex in exports:
        typer.echo(f"{ex.path}  {ex.topic}  {ex.rows} rows, {len(ex.columns)} columns")


@app.command("replay")
def replay_command(
    file: Path = typer.Argument(..., exists=True, dir_okay=False, help="An MCAP recording."),
    speed: float = typer.Option(
        1.0, "--speed", min=0.05, max=20.0, help="Time scale (2: twice as fast)."
    ),
    start: float = typer.Option(0.0, "--start", min=0.0, help="Skip the first T seconds \\[s]."),
    connect: list[str] = typer.Option([], "--connect", help="Zenoh endpoint to connect to."),
    listen: list[str] = typer.Option(
        [],
        "--listen",
        help="Zenoh endpoint to listen on, repeatable (default, with no --connect: "
        "tcp/127.0.0.1:7447, where a console connects by default).",
    ),
    robot: str = typer.Option(
        "sim",
        "--robot",
        help="Robot name of the replay's keys omnisurf_replay/<NAME>/ (refused while a live "
        "controller of NAME is on the network).",
    ),
    robot_feedback: bool = typer.Option(
        False,
        "--robot-feedback",
        help="Also publish /joint_states and the wrench, under omnisurf_replay/<NAME>/ros/.",
    ),
    wait: float = typer.Option(
        5.0, "--wait", min=0.0, help="Wait up to S seconds for a subscriber of the state key."
    ),
    paused: bool = typer.Option(False, "--paused", help="Start paused (show the first state)."),
    hold: bool = typer.Option(
        False, "--hold", help="At the end, stay (paused) for seeks until Ctrl-C instead of exiting."
    ),
) -> None:
    """Republishes a recorded session on Zenoh at its timing.

    The state and the events, as a controller would publish them, under the
    replay's own keys omnisurf_replay/<NAME>/ (never a live robot's, never the
    commands); `omnisurf console --replay --robot NAME` joins it. Refused while
    a live controller of NAME is on the network. Play, pause, speed and seek
    over Zenoh (omnisurf_replay/<NAME>/replay/control), the position on
    omnisurf_replay/<NAME>/replay/status.

    It answers omnisurf_replay/<NAME>/description with the recorded robot,
    scenario and parameters, so the console draws the robot and the surfaces.
    """
    # lazy: keeps `omnisurf --help` from loading Zenoh and the MCAP reader
    import signal

    from controller.description import MJCF_PATH
    from controller.params import from_dict
    from transport.recording.reader import killed_note
    from transport.replay.control import ReplayControlServer
    from transport.replay.description import DescriptionServer, recorded_description
    from transport.replay.live_guard import refuse_beside_live_robot
    from transport.replay.player import Replayer
    from transport.replay.stats import format_stats
    from transport.wire.errors import TransportError
    from transport.wire.session import open_session

    if not listen and not connect:
        listen = ["tcp/127.0.0.1:7447"]
    try:
        session = open_session(listen=listen, connect=connect)
    except TransportError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    server = description = None
    try:
        refuse_beside_live_robot(session, robot)
        replayer = Replayer(
            file,
            session,
            robot=robot,
            speed=speed,
            start_s=start,
            robot_feedback=robot_feedback,
            paused=paused,
            hold=hold,
        )
        for signum in (signal.SIGINT, signal.SIGTERM):  # a clean stop, with the summary
            # only a flag: stop() takes locks this very thread may be holding
            signal.signal(signum, lambda *_: replayer.request_stop())
        server = ReplayControlServer(session, robot, replayer)
        if not replayer.info["complete"]:
            typer.echo(f"replay: {killed_note(file)}", err=True)
        recorded = recorded_description(
            replayer.info, fallback_mjcf=MJCF_PATH, read_params=from_dict
        )
        for note in recorded.notes:
            typer.echo(f"replay: {note}", err=True)
        description = DescriptionServer(session, robot, recorded)
        stats = replayer.run(wait_subscriber_s=wait)
    except TransportError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    except KeyboardInterrupt:
        raise typer.Exit(130) from None
    finally:
        if description is not None:
            description.close()
        if server is not None:
            server.close()
        session.close()
    typer.echo(format_stats(stats), err=True)


@recording_app.command("repair")
def recording_repair_command(
    file: Path = typer.Argument(..., exists=True, dir_okay=False, help="A damaged recording."),
    out: Path | None = typer.Option(
        None, "--out", dir_okay=False, help="Output file (default: FILE with .repaired.mcap)."
    ),
    force: bool = typer.Option(False, "--force", help="Replace an existing output file."),
) -> None:
    """Recovers a killed writer's recording into a valid file.

    Every complete record is kept; prints a report as JSON. The input is
    never touched; an existing output is refused without --force.
    """
    # lazy: keeps `omnisurf --help` from loading the MCAP reader
    import json

    from transport.recording.repair import repair_recording

    target = out or file.with_suffix(".repaired.mcap")
    try:
        report = repair_recording(file, target, force=force)
    except (OSError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    typer.echo(json.dumps(report))
