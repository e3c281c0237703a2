"""The scenario loader: shipped scenarios load, --set and --seed apply, and a bad file is refused
with a ScenarioError naming the key, the value and what is allowed. Loading only: no simulation."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from controller.raster import RasterParams
from controller.spiral import SpiralParams
from sim.scenario import ScenarioError, load_scenario, parse_scenario
from sim.surfaces import Plane

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
SHIPPED = sorted(SCENARIOS.glob("*.toml"))

SURFACE = """
[[world.surfaces]]
kind = "plane"
pos = [0.82, 0.0, 0.95]
rpy = [0.0, -1.5707963267948966, 0.0]
"""


def write(tmp_path: Path, text: str, surface: bool = True) -> Path:
    """A scenario file of ``text``, with one valid surface appended unless told otherwise."""
    path = tmp_path / "scenario.toml"
    path.write_text(text + (SURFACE if surface else ""))
    return path


def refused(path: Path, *fragments: str, overrides: list[str] | None = None) -> str:
    """Loads ``path``, expects a ScenarioError whose message holds every fragment; returns it."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, overrides)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return message


# --- shipped scenarios ------------------------------------------------------------------------


OURS = ("pipe_spiral", "flat_panel", "dome", "wavy_panel", "base_square")


def test_the_example_scenarios_are_shipped_short_at_25_n() -> None:
    for name in OURS:
        scenario = load_scenario(SCENARIOS / f"{name}.toml")
        assert scenario.name == name
        assert scenario.duration <= 60.0
        assert scenario.controller.force_setpoint == 25.0


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_every_shipped_scenario_loads(path: Path) -> None:
    scenario = load_scenario(path)
    assert scenario.description
    assert scenario.surfaces
    times = [entry.t for entry in scenario.timeline]
    assert times == sorted(times)
    # The source is the scenario as run, standalone: it parses back to the same scenario.
    again = parse_scenario(tomllib.loads(scenario.source), base_dir=path.parent)
    assert again.controller == scenario.controller and again.timeline == scenario.timeline
    assert again.surfaces == scenario.surfaces and again.disturbances == scenario.disturbances


def test_the_square_wave_switches_the_acceleration_limit_off_then_on() -> None:
    scenario = load_scenario(SCENARIOS / "base_square.toml")
    changes = [(e.t, dict(e.set)) for e in scenario.timeline if e.set]
    assert changes[0] == (0.0, {"base.limit_acceleration": False})
    assert changes[-1][1] == {"base.limit_acceleration": True}
    assert 0.0 < changes[-1][0] < scenario.duration
    assert not any("approach" in e.actions for e in scenario.timeline)


def test_trajectories_are_parsed_into_their_parameters() -> None:
    spiral = load_scenario(SCENARIOS / "pipe_spiral.toml")
    specs = [e.trajectory for e in spiral.timeline if e.trajectory is not None]
    assert specs == [SpiralParams(pitch=0.03, outer_radius=0.1, speed=0.05)]
    flat = load_scenario(SCENARIOS / "flat_panel.toml")
    specs = [e.trajectory for e in flat.timeline if e.trajectory is not None]
    assert len(specs) == 1 and isinstance(specs[0], RasterParams)


# --- a minimal file and the defaults ----------------------------------------------------------


def test_a_file_with_only_a_surface_takes_the_defaults(tmp_path: Path) -> None:
    scenario = load_scenario(write(tmp_path, ""))
    assert scenario.name == "unnamed"
    assert scenario.duration == 30.0
    assert scenario.timestep == 0.001
    assert scenario.base_start == (0.0, 0.0, 0.0)
    assert scenario.coverage_radius == 0.02
    assert scenario.timeline == ()
    assert isinstance(scenario.surfaces[0], Plane)
    assert scenario.disturbances.seed == 0
    assert scenario.disturbances.ft is not None and scenario.disturbances.ft.noise_force == 1.75


def test_action_and_actions_merge_in_order(tmp_path: Path) -> None:
    text = '[[timeline]]\nt = 1.0\naction = "tare"\nactions = ["approach"]\n'
    (entry,) = load_scenario(write(tmp_path, text)).timeline
    assert entry.actions == ("tare", "approach")


# --- refusals -----------------------------------------------------------------------------------


def test_unknown_top_level_key(tmp_path: Path) -> None:
    refused(write(tmp_path, "[scenery]\nname = 'x'\n"), "scenery: unknown key", "'world'")


def test_no_surface(tmp_path: Path) -> None:
    refused(write(tmp_path, "[scenario]\nduration = 5.0\n", surface=False), "world.surfaces")


def test_unknown_surface_kind(tmp_path: Path) -> None:
    text = '[[world.surfaces]]\nkind = "cube"\npos = [1.0, 0.0, 1.0]\n'
    refused(write(tmp_path, text, surface=False), "world.surfaces[0].kind = 'cube'", "wavy_panel")


def test_unknown_key_in_a_surface(tmp_path: Path) -> None:
    text = (
        '[[world.surfaces]]\nkind = "sphere"\npos = [1.2, 0.0, 0.95]\nradius = 0.4\n'
        "rpy = [0.0, 0.0, 0.0]\n"
    )
    refused(
        write(tmp_path, text, surface=False),
        "world.surfaces[0].rpy: unknown key for a sphere",
        "['pos', 'radius']",
    )


def test_bad_surface_value(tmp_path: Path) -> None:
    text = '[[world.surfaces]]\nkind = "pipe"\npos = [1.07, 0.0, 0.95]\nradius = -0.25\n'
    refused(write(tmp_path, text, surface=False), "world.surfaces[0] (pipe)", "radius = -0.25")


def test_value_out_of_range(tmp_path: Path) -> None:
    message = refused(write(tmp_path, "[scenario]\nduration = -1\n"), "scenario.duration = -1")
    assert message == "scenario.duration = -1 s is not allowed: must be in [0.1, 3600.0]"


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ('[scenario]\nduration = "long"\n', "scenario.duration = 'long': expected a number [s]"),
        ("[world]\ntimestep = true\n", "world.timestep = True: expected a number"),
        (
            "[robot]\nbase_start = [0.0, 0.0]\n",
            "robot.base_start = [0.0, 0.0]: expected a list of 3",
        ),
        (
            "[controller]\nforce_setpoint = '25'\n",
            "controller.force_setpoint = '25': expected a number",
        ),
        (
            "[controller.base]\nlimit_acceleration = 1\n",
            "controller.base.limit_acceleration = 1: expected true or false",
        ),
        ("[disturbances]\nseed = 1.5\n", "disturbances.seed = 1.5: expected an integer"),
    ],
)
def test_wrong_type(tmp_path: Path, text: str, fragment: str) -> None:
    refused(write(tmp_path, text), fragment)


def test_bad_action(tmp_path: Path) -> None:
    text = '[[timeline]]\nt = 1.0\naction = "jump"\n'
    refused(write(tmp_path, text), "timeline[0].action = 'jump' is not allowed", "'approach'")


def test_timeline_entry_without_time_or_with_unknown_key(tmp_path: Path) -> None:
    refused(write(tmp_path, '[[timeline]]\naction = "tare"\n'), "timeline[0].t: missing")
    refused(write(tmp_path, "[[timeline]]\nt = 1.0\nspeed = 3\n"), "timeline[0].speed: unknown key")
    text = "[[timeline]]\nt = 1.0\ntool = [0.6, 0.0]\n"
    refused(write(tmp_path, text), "timeline[0].tool = [0.6, 0.0] is not allowed", "0.5")


@pytest.mark.parametrize(
    ("trajectory", "fragments"),
    [
        (
            '{ kind = "spiral", pitch = 0.0, outer_radius = 0.1, speed = 0.05 }',
            ("timeline[0].trajectory", "spiral.pitch = 0.0", "(0, 0.5]"),
        ),
        (
            '{ kind = "raster", width = 0.3, step_over = 0.03, passes = 2.5, speed = 0.05 }',
            ("timeline[0].trajectory", "raster.passes = 2.5", "integer"),
        ),
        (
            '{ kind = "raster", width = 0.3, step_over = 0.03, passes = 2, speed = 0.05, '
            "angle = 1 }",
            ("timeline[0].trajectory.angle: unknown key for a raster",),
        ),
        ('{ kind = "zigzag" }', ("timeline[0].trajectory.kind = 'zigzag'", "'raster'")),
    ],
)
def test_bad_trajectory(tmp_path: Path, trajectory: str, fragments: tuple[str, ...]) -> None:
    text = f'[[timeline]]\nt = 1.0\naction = "auto"\ntrajectory = {trajectory}\n'
    refused(write(tmp_path, text), *fragments)


@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        (
            "[controller]\nstiffness = 1.0\n",
            ("controller.unknown parameter 'stiffness'", "admittance"),
        ),
        ("[controller.admittance]\nspring = 1.0\n", ("'admittance.spring'", "mass")),
        (
            "[controller.admittance]\nmass = 0.0\n",
            ("controller.admittance.mass = 0.0", "[0.01, 100]"),
        ),
        ("[controller]\nforce_setpoint = -25.0\n", ("force_setpoint = -25.0", "(0, 50.0]")),
        ("[controller]\nweights = 'heavy'\n", ("weights = 'heavy'", "shared_base")),
    ],
)
def test_bad_controller_parameter(tmp_path: Path, text: str, fragments: tuple[str, ...]) -> None:
    refused(write(tmp_path, text), *fragments)


def test_bad_timeline_set(tmp_path: Path) -> None:
    text = "[[timeline]]\nt = 1.0\nset = { admittance = { mass = -1.0 } }\n"
    refused(write(tmp_path, text), "timeline[0].set: admittance.mass = -1.0")
    text = "[[timeline]]\nt = 1.0\nset = { stiffness = 1.0 }\n"
    refused(write(tmp_path, text), "timeline[0].set: unknown parameter 'stiffness'")


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("[disturbances.ft]\nnoise_force = -1.0\n", "disturbances.ft.noise_force = -1.0"),
        ("[disturbances.base]\nslip = 0.5\n", "disturbances.base.slip = 0.5"),
        ("[disturbances.ft]\nnoise = 1.0\n", "disturbances.ft.noise: unknown key"),
        ("[disturbances.arm]\nlatency_ticks = 1.5\n", "disturbances.arm.latency_ticks = 1.5"),
        ("[disturbances]\nwind = true\n", "disturbances.wind: unknown key"),
        ("[disturbances]\nft = 3\n", "disturbances.ft = 3: expected a table, true or false"),
        ("[disturbances]\nseed = -1\n", "disturbances.seed = -1"),
    ],
)
def test_bad_disturbance(tmp_path: Path, text: str, fragment: str) -> None:
    refused(write(tmp_path, text), fragment)


@pytest.mark.parametrize("item", ["controller.admittance.mass", "=1.2", " = 3"])
def test_malformed_set(tmp_path: Path, item: str) -> None:
    refused(write(tmp_path, ""), "expected key=value", overrides=[item])


def test_set_into_a_value_that_is_not_a_table(tmp_path: Path) -> None:
    refused(
        write(tmp_path, "[scenario]\nduration = 5.0\n"),
        "scenario.duration.x",
        overrides=["scenario.duration.x=1"],
    )


def test_set_value_is_validated_like_the_file(tmp_path: Path) -> None:
    refused(write(tmp_path, ""), "scenario.duration = -1", overrides=["scenario.duration=-1"])
    refused(write(tmp_path, ""), "unknown key", overrides=["scenery.name=x"])


def test_unreadable_or_invalid_toml(tmp_path: Path) -> None:
    refused(tmp_path / "missing.toml", "cannot read scenario")
    refused(write(tmp_path, "[scenario\n"), "not valid TOML")


# --- overrides ----------------------------------------------------------------------------------


def test_set_overrides_apply(tmp_path: Path) -> None:
    path = write(tmp_path, "[scenario]\nduration = 5.0\n")
    scenario = load_scenario(
        path,
        [
            "controller.admittance.mass=1.2",
            "disturbances.ft=false",
            "scenario.duration=10",
            "controller.weights=shared_base",
            "scenario.name=a name with spaces",
        ],
    )
    assert scenario.controller.admittance.mass == 1.2
    assert scenario.disturbances.ft is None
    assert scenario.disturbances.base is not None
    assert scenario.duration == 10.0
    assert scenario.controller.weights[0] == 100.0
    assert scenario.name == "a name with spaces"
    assert "# --set controller.admittance.mass=1.2" in scenario.source


def test_set_overrides_the_file_and_seed_replaces_its_seed(tmp_path: Path) -> None:
    path = write(tmp_path, "[controller.admittance]\nmass = 2.0\n[disturbances]\nseed = 4\n")
    scenario = load_scenario(path, ["controller.admittance.mass=1.2"], seed=9)
    assert scenario.controller.admittance.mass == 1.2
    assert scenario.disturbances.seed == 9
    assert "# --seed 9" in scenario.source
    assert load_scenario(path).disturbances.seed == 4


def test_disturbances_false_is_the_ideal_robot(tmp_path: Path) -> None:
    scenario = load_scenario(write(tmp_path, "disturbances = false\n"))
    d = scenario.disturbances
    assert (d.ft, d.base, d.tool, d.arm.latency_ticks) == (None, None, None, 0)


def test_one_profile_field_changed_keeps_the_others(tmp_path: Path) -> None:
    scenario = load_scenario(write(tmp_path, "[disturbances.base]\nlag = 0.3\n"))
    base = scenario.disturbances.base
    assert base is not None and base.lag == 0.3 and base.acceleration_limit == 1.0


# --- checks that span several keys ------------------------------------------------------------


def test_a_short_max_velocity_is_refused(tmp_path: Path) -> None:
    refused(write(tmp_path, "[controller.base]\nmax_velocity = [0.3, 0.3]\n"), "max_velocity")


def test_timeline_sets_are_checked_together(tmp_path: Path) -> None:
    text = (
        "[[timeline]]\nt = 1.0\nset = { contact = { force_limit = 30.0 } }\n"
        "[[timeline]]\nt = 2.0\nset = { force_setpoint = 40.0 }\n"
    )
    refused(write(tmp_path, text), "force_setpoint")


def test_a_timestep_that_does_not_divide_the_control_period_is_refused(tmp_path: Path) -> None:
    refused(write(tmp_path, "[world]\ntimestep = 0.0003\n"), "world.timestep")
