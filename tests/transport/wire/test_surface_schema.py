"""The surface schema is the one home of the surfaces' keys and defaults: the simulator's surface
classes take exactly its defaults, and the console draws with them."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from console.surfaces import parse_scenario
from sim.scenario import SURFACE_KINDS
from transport.wire.surface_schema import DEFAULTS, KINDS, rpy_matrix


def test_every_simulated_kind_has_its_optional_keys_and_defaults_in_the_schema() -> None:
    assert set(SURFACE_KINDS) == set(KINDS)
    for kind, cls in SURFACE_KINDS.items():
        optional = {
            f.name: f.default
            for f in dataclasses.fields(cls)
            if f.init and f.default is not dataclasses.MISSING
        }
        assert optional == dict(DEFAULTS[kind]), kind


def test_the_console_draws_a_default_pipe_with_the_schema_defaults() -> None:
    shapes, notes = parse_scenario('[[world.surfaces]]\nkind = "pipe"\npos = [1.0, 0.0, 0.5]\n')
    assert notes == []
    (pipe,) = shapes
    assert pipe.params == {
        "radius": DEFAULTS["pipe"]["radius"],
        "length": DEFAULTS["pipe"]["length"],
    }
    assert np.array_equal(pipe.rotation, np.eye(3))


def test_rpy_is_fixed_axis_roll_then_pitch_then_yaw() -> None:
    r, p, y = 0.3, -0.4, 1.1
    Rx = rpy_matrix((r, 0, 0))
    Ry = rpy_matrix((0, p, 0))
    Rz = rpy_matrix((0, 0, y))
    assert np.allclose(rpy_matrix((r, p, y)), Rz @ Ry @ Rx, atol=1e-15)
    assert np.allclose(rpy_matrix((0, 0, math.pi / 2)) @ [1, 0, 0], [0, 1, 0])


def test_consoles_get_mesh_file_names_not_the_controllers_directories() -> None:
    from transport.wire.surface_schema import shared_scenario_toml

    source = (
        '# panel.toml\n[[world.surfaces]]\nkind = "mesh"\npos = [1.0, 0.0, 0.5]\n'
        'path = "/home/operator/secret/project/panel.stl"\n'
    )
    shared = shared_scenario_toml(source)
    assert "/home/operator" not in shared and 'path = "panel.stl"' in shared
    assert shared.startswith("# panel.toml\n")
    assert shared_scenario_toml("x = " + "[" * 600 + "]" * 600) == ""
    assert shared_scenario_toml("[broken") == ""
