"""Scenario files (TOML): the world, the robot's start, controller parameters, the disturbance
profile and the operator's script. ``docs/scenarios.md`` lists every key.

A bad file is refused with a ``ScenarioError`` that names the key, the value and what is
allowed; nothing is guessed.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tomli_w

from controller.errors import ParameterError
from controller.params import ControllerParams, from_dict, with_overrides
from controller.raster import RasterParams
from controller.spiral import SpiralParams
from sim.disturbances import (
    ArmProfile,
    BaseProfile,
    Disturbances,
    FtSensorProfile,
    ToolProfile,
)
from sim.scenario_fields import (
    ScenarioError,
    apply_override,
    flatten,
    number,
    only,
    subtable,
    vector,
)
from sim.surfaces import Cylinder, MeshSurface, Pipe, Plane, Sphere, Surface, WavyPanel
from transport.wire.toml_bounds import toml_problem

SURFACE_KINDS: dict[str, type] = {
    "pipe": Pipe,
    "plane": Plane,
    "sphere": Sphere,
    "cylinder": Cylinder,
    "wavy_panel": WavyPanel,
    "mesh": MeshSurface,
}
ACTIONS = ("tare", "approach", "retract", "stop", "teleop", "auto", "estop", "reset")
TRAJECTORY_KINDS = {"raster": RasterParams, "spiral": SpiralParams}
DEFAULT_ARM_START = (-0.4291, -1.6712, 2.2232, -0.552, 1.1417, -1.5708)
"""Tool level and pointing forward (+x of base_link) 0.58 m ahead of the arm, at 0.95 m."""


TrajectorySpec = RasterParams | SpiralParams


@dataclass(frozen=True, slots=True)
class TimelineEntry:
    """One line of the operator's script.

    Attributes:
        t: when [s] from the start.
        tool: joystick tool velocity (x, y) in the tool frame [m/s], held until changed.
        base: joystick base velocity (v_x, v_y [m/s], ω [rad/s]), held until changed.
        ramp: time over which the joystick moves to the new values [s] (0: a step).
        actions: requests, in order.
        trajectory: the automatic-mode trajectory chosen at this time.
        set: controller parameter changes (dotted keys) applied at this time.
    """

    t: float
    tool: tuple[float, float] | None = None
    base: tuple[float, float, float] | None = None
    ramp: float = 0.0
    actions: tuple[str, ...] = ()
    trajectory: TrajectorySpec | None = None
    set: tuple[tuple[str, Any], ...] = ()


@dataclass(frozen=True, slots=True)
class Scenario:
    """A whole scenario, validated.

    Attributes:
        name, description: for reports.
        duration: simulated time [s].
        surfaces: the world's surfaces.
        timestep: physics step [s].
        base_start: base pose (x, y [m], yaw [rad]).
        arm_start: arm joint angles [rad].
        controller: the law's parameters.
        disturbances: the disturbance profile (with its seed).
        timeline: the operator's script, sorted by time.
        coverage_radius: radius of the brush's working disc, for coverage [m].
        source: the TOML text it came from, with overrides applied (for recordings).
    """

    name: str
    description: str
    duration: float
    surfaces: tuple[Surface, ...]
    timestep: float
    base_start: tuple[float, float, float]
    arm_start: tuple[float, ...]
    controller: ControllerParams
    disturbances: Disturbances
    timeline: tuple[TimelineEntry, ...]
    coverage_radius: float
    source: str


def load_scenario(
    path: str | Path, overrides: list[str] | None = None, seed: int | None = None
) -> Scenario:
    """Reads and validates a scenario file.

    Args:
        path: the TOML file.
        overrides: ``key=value`` strings, dotted keys into the file (``controller.dt=0.002``,
            ``disturbances.base=false``); values are TOML (numbers, booleans, strings, lists).
        seed: replaces ``disturbances.seed``.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"scenario {path}: not UTF-8 text") from None
    if problem := toml_problem(text):
        raise ScenarioError(f"scenario {path}: {problem}")
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    for item in overrides or []:
        apply_override(table, item)
    if seed is not None:
        table.setdefault("disturbances", {})
        if not isinstance(table["disturbances"], dict):
            raise ScenarioError("disturbances must be a table to take a seed")
        table["disturbances"]["seed"] = seed
    source = _dump_source(table, path, overrides, seed)
    return parse_scenario(table, base_dir=path.parent, source=source)


def parse_scenario(table: dict[str, Any], base_dir: Path, source: str = "") -> Scenario:
    """Validates a parsed TOML table into a Scenario."""
    only(table, "", {"scenario", "world", "robot", "controller", "disturbances", "timeline"})
    head = subtable(table, "scenario")
    only(head, "scenario.", {"name", "description", "duration", "coverage_radius"})
    duration = number(head, "scenario.duration", "duration", 30.0, 0.1, 3600.0, "s")
    world = subtable(table, "world")
    only(world, "world.", {"timestep", "surfaces"})
    timestep = number(world, "world.timestep", "timestep", 0.001, 0.0002, 0.002, "s")
    surfaces_raw = world.get("surfaces", [])
    if not isinstance(surfaces_raw, list) or not surfaces_raw:
        raise ScenarioError("world.surfaces: need at least one [[world.surfaces]] table")
    surfaces = tuple(
        _surface(s, f"world.surfaces[{i}]", base_dir) for i, s in enumerate(surfaces_raw)
    )
    robot = subtable(table, "robot")
    only(robot, "robot.", {"base_start", "arm_start"})
    base_start = vector(robot, "robot.base_start", "base_start", (0.0, 0.0, 0.0), 3, 100.0)
    arm_start = vector(robot, "robot.arm_start", "arm_start", DEFAULT_ARM_START, 6, 2 * math.pi)
    try:
        controller = from_dict(subtable(table, "controller"))
    except ParameterError as exc:
        raise ScenarioError(f"controller.{exc}") from None
    ratio = controller.dt / timestep
    if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
        raise ScenarioError(
            f"world.timestep = {timestep} s must divide controller.dt = {controller.dt} s"
            " into a whole number of physics steps"
        )
    disturbances = _disturbances(table.get("disturbances", {}))
    timeline = _timeline(table.get("timeline", []), duration, controller)
    return Scenario(
        name=str(head.get("name", "unnamed")),
        description=str(head.get("description", "")),
        duration=duration,
        surfaces=surfaces,
        timestep=timestep,
        base_start=base_start,  # type: ignore[arg-type]
        arm_start=arm_start,
        controller=controller,
        disturbances=disturbances,
        timeline=timeline,
        coverage_radius=number(
            head, "scenario.coverage_radius", "coverage_radius", 0.02, 0.001, 0.2, "m"
        ),
        source=source,
    )


# --- pieces ---------------------------------------------------------------------------------


def _surface(raw: Any, key: str, base_dir: Path) -> Surface:
    if not isinstance(raw, dict):
        raise ScenarioError(f"{key}: expected a table, got {raw!r}")
    kind = raw.get("kind")
    if kind not in SURFACE_KINDS:
        raise ScenarioError(f"{key}.kind = {kind!r} is not allowed: one of {sorted(SURFACE_KINDS)}")
    cls = SURFACE_KINDS[kind]
    allowed = {f.name for f in dataclasses.fields(cls) if f.init}
    kwargs: dict[str, Any] = {}
    for name, value in raw.items():
        if name == "kind":
            continue
        if name not in allowed:
            raise ScenarioError(
                f"{key}.{name}: unknown key for a {kind}; allowed {sorted(allowed)}"
            )
        if isinstance(value, list):
            value = tuple(value)
        if name == "path":
            value = str((base_dir / str(value)).resolve())
        kwargs[name] = value
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ScenarioError(f"{key} ({kind}): {exc}") from None
    except ValueError as exc:
        raise ScenarioError(f"{key} ({kind}): {exc}") from None


_PROFILES: dict[str, type] = {
    "ft": FtSensorProfile,
    "base": BaseProfile,
    "arm": ArmProfile,
    "tool": ToolProfile,
}


def _disturbances(raw: Any) -> Disturbances:
    if raw is False:
        return Disturbances.none()
    if not isinstance(raw, dict):
        raise ScenarioError(f"disturbances = {raw!r}: expected a table or false")
    only(raw, "disturbances.", set(_PROFILES) | {"seed"})
    seed = raw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise ScenarioError(f"disturbances.seed = {seed!r}: expected an integer >= 0")
    parts: dict[str, Any] = {}
    for name, cls in _PROFILES.items():
        value = raw.get(name, True)
        if value is False:
            if name == "arm":
                parts[name] = ArmProfile(latency_ticks=0)
            else:
                parts[name] = None
            continue
        if value is True:
            parts[name] = cls()
            continue
        if not isinstance(value, dict):
            raise ScenarioError(f"disturbances.{name} = {value!r}: expected a table, true or false")
        fields = {f.name: f for f in dataclasses.fields(cls)}
        hints = typing.get_type_hints(cls)
        for k, v in value.items():
            if k not in fields:
                raise ScenarioError(
                    f"disturbances.{name}.{k}: unknown key; allowed {sorted(fields)}"
                )
            if hints[k] is int and (isinstance(v, bool) or not isinstance(v, int)):
                raise ScenarioError(f"disturbances.{name}.{k} = {v!r}: expected an integer")
        try:
            parts[name] = cls(**value)
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None
    return Disturbances(seed=seed, **parts)


def _timeline(raw: Any, duration: float, controller: ControllerParams) -> tuple[TimelineEntry, ...]:
    if not isinstance(raw, list):
        raise ScenarioError("timeline: expected a list of [[timeline]] tables")
    entries = []
    allowed = {"t", "tool", "base", "ramp", "action", "actions", "trajectory", "set"}
    # Parameter changes accumulate in time order: each is checked against the ones before it.
    order = sorted(
        range(len(raw)), key=lambda i: raw[i].get("t", 0.0) if isinstance(raw[i], dict) else 0.0
    )
    for i in order:
        item = raw[i]
        key = f"timeline[{i}]"
        if not isinstance(item, dict):
            raise ScenarioError(f"{key}: expected a table, got {item!r}")
        only(item, f"{key}.", allowed)
        if "t" not in item:
            raise ScenarioError(f"{key}.t: missing (time of the entry [s])")
        t = number(item, f"{key}.t", "t", 0.0, 0.0, 3600.0, "s")  # later than the end: never fires
        tool = item.get("tool")
        if tool is not None:
            tool = vector(item, f"{key}.tool", "tool", (0.0, 0.0), 2, 0.5)
        base = item.get("base")
        if base is not None:
            base = vector(item, f"{key}.base", "base", (0.0, 0.0, 0.0), 3, 1.5)
        ramp = number(item, f"{key}.ramp", "ramp", 0.0, 0.0, 60.0, "s")
        actions = item.get("actions", [])
        if "action" in item:
            actions = [item["action"], *actions]
        if not isinstance(actions, list):
            raise ScenarioError(f"{key}.actions = {actions!r}: expected a list of actions")
        for a in actions:
            if a not in ACTIONS:
                raise ScenarioError(f"{key}.action = {a!r} is not allowed: one of {list(ACTIONS)}")
        trajectory = item.get("trajectory")
        if trajectory is not None:
            trajectory = _trajectory(trajectory, f"{key}.trajectory")
        changes = item.get("set", {})
        if not isinstance(changes, dict):
            raise ScenarioError(f"{key}.set: expected a table of controller parameters")
        flat = flatten(changes)
        try:
            controller = with_overrides(controller, flat)
        except ParameterError as exc:
            raise ScenarioError(f"{key}.set: {exc}") from None
        entries.append(
            TimelineEntry(
                t=t,
                tool=tool,  # type: ignore[arg-type]
                base=base,  # type: ignore[arg-type]
                ramp=ramp,
                actions=tuple(actions),
                trajectory=trajectory,
                set=tuple(flat.items()),
            )
        )
    return tuple(sorted(entries, key=lambda e: e.t))


def _trajectory(raw: Any, key: str) -> TrajectorySpec:
    if not isinstance(raw, dict):
        raise ScenarioError(f"{key}: expected a table")
    kind = raw.get("kind")
    if kind not in TRAJECTORY_KINDS:
        raise ScenarioError(
            f"{key}.kind = {kind!r} is not allowed: one of {sorted(TRAJECTORY_KINDS)}"
        )
    cls = TRAJECTORY_KINDS[kind]
    fields = {f.name for f in dataclasses.fields(cls)}
    args = {k: v for k, v in raw.items() if k != "kind"}
    for k in args:
        if k not in fields:
            raise ScenarioError(f"{key}.{k}: unknown key for a {kind}; allowed {sorted(fields)}")
    try:
        return cls(**args)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{key}: {exc}") from None


def _dump_source(
    table: dict[str, Any], path: Path, overrides: list[str] | None, seed: int | None
) -> str:
    """The scenario as it runs: the file with its overrides and seed applied, as TOML, mesh
    paths made absolute, so that it alone reproduces the run (``parse_scenario`` of it)."""
    doc = copy.deepcopy(table)
    for surface in doc.get("world", {}).get("surfaces", []):
        if isinstance(surface, dict) and isinstance(surface.get("path"), str):
            surface["path"] = str((path.parent / surface["path"]).resolve())
    lines = [f"# {path.name}"]
    lines += [f"# --set {o}" for o in overrides or []]
    if seed is not None:
        lines.append(f"# --seed {seed}")
    lines.append("# (applied below)")
    return "\n".join(lines) + "\n" + tomli_w.dumps(doc)


def parse_recorded(text: str) -> Scenario:
    """The scenario a recording ran, from its recorded TOML: the scenario as run (overrides
    applied, mesh paths absolute), so no base directory applies.

    Raises:
        ScenarioError: the text is not a scenario of this version.
    """
    if problem := toml_problem(text):
        raise ScenarioError(f"recorded scenario: {problem}")
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"recorded scenario: not TOML ({exc})") from exc
    return parse_scenario(table, base_dir=Path("."), source=text)
