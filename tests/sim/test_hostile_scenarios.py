"""Hostile scenario files are refused with a ScenarioError naming the bound, never another
exception; a console shows a note instead of crashing."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from console.surfaces import parse_scenario as console_parse
from sim.scenario import ScenarioError, load_scenario, parse_recorded

DEEP = "x = " + "[" * 600 + "]" * 600 + "\n"


def test_a_600_deep_toml_is_a_scenario_error_naming_the_bound(tmp_path: Path) -> None:
    path = tmp_path / "deep.toml"
    path.write_text(DEEP)
    with pytest.raises(ScenarioError, match="nested 600 deep: allowed at most 32"):
        load_scenario(path)
    with pytest.raises(ScenarioError, match="nested 600 deep"):
        parse_recorded(DEEP)


def test_a_deep_inline_table_and_a_huge_file_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "tables.toml"
    path.write_text("x = " + "{a = " * 500 + "1" + "}" * 500 + "\n")
    with pytest.raises(ScenarioError, match="nested 500 deep"):
        load_scenario(path)
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * (2 << 20) + "\n")
    with pytest.raises(ScenarioError, match="bytes of TOML: allowed at most 1048576"):
        load_scenario(big)
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ScenarioError, match="not UTF-8"):
        load_scenario(binary)


def test_a_console_notes_a_hostile_description_instead_of_crashing() -> None:
    shapes, notes = console_parse(DEEP)
    assert shapes == [] and notes and "nested 600 deep" in notes[0]


@settings(max_examples=150, deadline=None)
@given(st.text(alphabet=st.sampled_from(list("[]{}=\"'#\n ax1.,")), max_size=400))
def test_any_text_gives_a_scenario_or_a_scenario_error(text: str) -> None:
    try:
        scenario = parse_recorded(text)
    except ScenarioError as exc:
        assert str(exc)  # the project's error, with a message
    else:
        assert scenario.source == text
    shapes, notes = console_parse(text)  # never raises
    assert isinstance(shapes, list) and isinstance(notes, list)


def test_a_bad_mesh_file_is_refused_naming_its_format_without_echoing_it(tmp_path: Path) -> None:
    from sim.errors import SurfaceError
    from sim.surfaces.mesh_io import parse_mesh, read_mesh_bytes

    secret = "token-0123456789abcdef"
    obj = tmp_path / "bad.obj"
    obj.write_text(f"v 0 0 0\nv 1 0 0\nv {secret} 0 0\nf 1 2 3\n")
    with pytest.raises(SurfaceError, match="could not be read as OBJ") as exc:
        parse_mesh(read_mesh_bytes(obj), obj.suffix, obj)
    assert secret not in str(exc.value)
    stl = tmp_path / "bad.stl"
    stl.write_text(f"solid x\nfacet normal 0 0 1\nouter loop\nvertex {secret} 0 0\nendloop\n")
    with pytest.raises(SurfaceError, match="STL has no triangles") as exc:
        parse_mesh(read_mesh_bytes(stl), stl.suffix, stl)
    assert secret not in str(exc.value)
