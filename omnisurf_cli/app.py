"""The ``omnisurf`` application object and the helpers its commands share."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

import typer

app = typer.Typer(
    help="Force-controlled surface tracking with omnidirectional mobile manipulators.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
bench_app = typer.Typer(help="Benchmarks: print figures as JSON, never pass/fail on timing.")
app.add_typer(bench_app, name="bench")


# ``--scenario``: the simulated world's scenario file, for the commands that run one.
SCENARIO_OPTION = typer.Option(
    None,
    "--scenario",
    exists=True,
    dir_okay=False,
    help="Scenario TOML of the simulated world (default: pipe_brushing.toml of scenarios/).",
)


def _robot_profile_option(scope: str) -> Any:
    return typer.Option(
        None,
        "--robot-profile",
        exists=True,
        dir_okay=False,
        help=f"{scope}The robot profile TOML: topics and types, namespace, joint prefix, limits "
        "(default: the shipped RB-Kairos + UR5e one).",
    )


# ``--robot-profile FILE`` of every command on the real robot's path (the controller's applies to
# its ros target only).
ROBOT_PROFILE_OPTION = _robot_profile_option("")
ROS_ROBOT_PROFILE_OPTION = _robot_profile_option("--target ros: ")


class FieldDefault:
    """An option's default read from a config dataclass, so the dataclass states it once.

    ``typer.Option(default_factory=FieldDefault(_ros_config, "stale_after"))``: click calls it
    for the value when the option is not given, and ``--help`` shows ``str()`` of it (a plain
    function would show "(dynamic)"). The config's module is imported only then, not for
    ``omnisurf --help``.

    Args:
        config: returns the config built from its defaults, e.g. ``RosRobotConfig()``.
        name: the field, dotted for a nested one (``topics.namespace``).
    """

    def __init__(self, config: Callable[[], Any], name: str) -> None:
        self.config = config
        self.name = name

    def __call__(self) -> Any:
        value = self.config()
        for part in self.name.split("."):
            value = getattr(value, part)
        return value

    def __str__(self) -> str:
        return str(self())


def load_or_exit(path: Path, overrides: list[str], seed: int | None):  # noqa: ANN202
    # lazy: keeps `omnisurf --help` from loading MuJoCo
    from sim.errors import SimError
    from sim.scenario import load_scenario

    try:
        return load_scenario(path, overrides, seed)
    except (SimError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


def cannot_write(out: Path, exc: BaseException, again: str) -> NoReturn:
    """Exits 1 on outputs that could not be written into ``out`` (a full disk, a path that is a
    folder, no permission): what failed, that each file there is whole (``analysis.files``),
    and ``again``, what to do once the cause is gone."""
    typer.echo(
        f"error: cannot write into {out}: {exc}. Each file there is whole: this command's, or an "
        f"earlier one's where it stopped before writing it; {again}.",
        err=True,
    )
    raise typer.Exit(1)


def run_with_progress(sc, runner, label: str = ""):  # noqa: ANN001, ANN202
    # lazy: rich's progress bars only for the commands that run a scenario
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(
        TextColumn(f"[bold]{label or sc.name}"),
        BarColumn(),
        TextColumn("{task.completed:.1f}/{task.total:.1f} s simulated"),
        TimeRemainingColumn(),
        transient=False,
    ) as progress:
        task = progress.add_task("run", total=sc.duration)
        return runner(sc, on_progress=lambda done, total: progress.update(task, completed=done))
